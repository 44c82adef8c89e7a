// Organ segmentation on synthetic B-mode frames: fluid is told from hypoechoic solids by its echo-free interior,
// a bowel target is not a vessel in a hypoechoic sheath, a 7 mm appendix is found, uncoupled scanlines (and the
// lines the smoothing mixes with them) are never segmented, and a kidney is told from a hypoechoic region
// without an outline.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>

#include "agent/segmentation.h"
#include "sim/random.h"

using namespace russ;
using namespace russ::rt;

namespace {
constexpr int N = 128, S = 256;

// A frame of the simulator's probe geometry (70°, R = 50 mm, 16 cm) filled by `value(line, sample, depth_mm,
// lateral_mm)`, plus speckle-like jitter of `jitter` on every sample above the noise floor.
UltrasoundFrame frame(const std::function<double(int, int, double, double)>& value, double jitter = 0.06) {
  UltrasoundFrame f;
  f.lines = N, f.samples = S, f.fov_rad = 70.0 * M_PI / 180, f.radius_m = 0.05, f.depth_m = 0.16;
  f.data.resize(size_t(N) * S);
  sim::Rng rng(7);
  for (int i = 0; i < N; ++i)
    for (int k = 0; k < S; ++k) {
      const double r = 50.0 + (k + 0.5) * 160.0 / S, th = f.line_angle(i);
      const double lat = r * std::sin(th), dep = r * std::cos(th) - 50.0;
      double v = value(i, k, dep, lat);
      if (v > 0.02) v += jitter * rng.normal();
      f.data[size_t(i) * S + k] = float(std::clamp(v, 0.0, 1.0));
    }
  return f;
}
double disc(double dep, double lat, double c_dep, double c_lat) { return std::hypot(dep - c_dep, lat - c_lat); }
// Soft tissue with a bright deep fascia (tissue beneath anything above it).
double tissue(double dep) { return dep > 120 && dep < 126 ? 0.9 : 0.45; }
}  // namespace

TEST(Segmentation, FluidIsEchoFreeButHypoechoicCartilageIsNot) {
  // Two 12 mm discs at 60 mm depth: fluid (no echo) on the left, cartilage-like on the right (internal echoes at
  // display ≈ 0.09, inside the anechoic band after smoothing but never at the noise floor).
  const UltrasoundFrame f = frame([](int, int, double dep, double lat) {
    if (disc(dep, lat, 60, -25) < 6) return 0.0;
    if (disc(dep, lat, 60, 25) < 6) return 0.09;
    return tissue(dep);
  }, 0.02);
  const std::vector<Detection> c = segment_candidates(f, "portal_vein");
  int fluid = 0;
  for (const Detection& d : c) {
    if (!d.found) continue;
    EXPECT_LT(d.lateral_mm, 0) << "a hypoechoic solid (noise fraction " << d.noise_fraction << ") was taken for fluid";
    if (std::abs(d.lateral_mm + 25) < 4 && std::abs(d.depth_mm - 60) < 4) {
      ++fluid;
      EXPECT_GT(d.noise_fraction, 0.7);
    }
  }
  EXPECT_EQ(fluid, 1);
}

TEST(Segmentation, ABowelTargetIsNotAVesselInAHypoechoicSheath) {
  // A 10 mm vessel (no echo) in a 5 mm hypoechoic sheath (display 0.2: a wall the band cannot tell from gut wall)
  // on the left; on the right a target-shaped bowel section: 5 mm hypoechoic wall
  // (display 0.2) around echogenic content (0.53).
  const UltrasoundFrame f = frame([](int, int, double dep, double lat) {
    const double rv = disc(dep, lat, 60, -30), rb = disc(dep, lat, 60, 30);
    if (rv < 5) return 0.0;
    if (rb < 7) return 0.53;
    if (rb < 12) return 0.2;
    return rv < 10 ? 0.2 : tissue(dep);
  }, 0.05);
  const std::vector<Detection> c = segment_candidates(f, "stomach");
  int bowel = 0;
  for (const Detection& d : c) {
    if (!d.found) continue;
    EXPECT_GT(d.lateral_mm, 0) << "the sheath of the vessel (" << d.area_mm2 << " mm², noise fraction " << d.noise_fraction
                               << ") was taken for bowel";
    if (std::abs(d.lateral_mm - 30) < 5 && std::abs(d.depth_mm - 60) < 5) ++bowel;
  }
  EXPECT_EQ(bowel, 1);
}

TEST(Segmentation, FindsASevenMillimetreAppendixInBrighterTissue) {
  // The appendix: a 7 mm hypoechoic tube section (display 0.2) at 55 mm depth in tissue of display 0.45.
  const UltrasoundFrame f = frame([](int, int, double dep, double lat) {
    if (disc(dep, lat, 55, 10) < 3.5) return 0.2;
    return tissue(dep);
  }, 0.03);
  const std::vector<Detection> c = segment_candidates(f, "appendix");
  ASSERT_TRUE(c.front().found);
  EXPECT_NEAR(c.front().lateral_mm, 10, 2);
  EXPECT_NEAR(c.front().depth_mm, 55, 2);
  EXPECT_GT(c.front().area_mm2, 20);  // most of the 38 mm² section, not just its core
}

TEST(Segmentation, UncoupledScanlinesAreNotSegmented) {
  // Lines 118–127 are uncoupled (ring-down in the first 8 mm, then nothing). A 4 mm wide vessel runs down
  // lines 114–117 beside them, and a 12 mm vessel lies well inside the coupled part. The smoothing mixes the
  // blank lines with their neighbours, so the dark strip along the air gap would read as a large "vessel"
  // that is mostly lines without any echo; it is not segmented, the vessel inside is.
  const UltrasoundFrame f = frame([](int i, int, double dep, double lat) {
    if (i >= 118) return dep < 8 ? 0.8 : 0.0;
    if (i >= 114 && dep > 45 && dep < 75) return 0.0;
    if (disc(dep, lat, 60, 0) < 6) return 0.0;
    return tissue(dep);
  }, 0.03);
  const std::vector<Detection> c = segment_candidates(f, "portal_vein");
  bool inside = false;
  for (const Detection& d : c) {
    if (!d.found) continue;
    EXPECT_LT(d.line, 110) << "a " << d.area_mm2 << " mm² component centred on line " << d.line << ", at the air gap";
    inside |= std::abs(d.lateral_mm) < 3 && std::abs(d.depth_mm - 60) < 3;
  }
  EXPECT_TRUE(inside);
}

TEST(Segmentation, AKidneyIsOutlinedByItsFatButAHypoechoicRegionWithoutAnOutlineIsNoKidney) {
  // Left: a kidney section at 70 mm depth: cortex (display 0.25) around a bright sinus (0.6), in a 5 mm rim
  // of perirenal fat (0.65), in soft tissue of 0.45. Right: a region of the same darkness at its core that
  // fades into the surrounding tissue over 2 cm (what slow attenuation or muscle texture gives), with no
  // outline; its dark core is as large as the kidney section.
  const UltrasoundFrame f = frame([](int, int, double dep, double lat) {
    const double e = std::hypot((lat + 30) / 20, (dep - 70) / 13);
    if (std::hypot((lat + 30) / 8, (dep - 70) / 4) < 1) return 0.6;
    if (e < 1) return 0.25;
    if (std::hypot((lat + 30) / 25, (dep - 70) / 18) < 1) return 0.65;
    const double g = std::exp(-std::pow(disc(dep, lat, 80, 30) / 18, 2));
    return tissue(dep) - 0.22 * g;
  }, 0.04);
  const std::vector<Detection> c = segment_candidates(f, "kidney");
  int kidney = 0;
  for (const Detection& d : c) {
    if (!d.found) continue;
    EXPECT_LT(d.lateral_mm, 0) << "a " << d.area_mm2 << " mm² region without an outline (step " << d.border_contrast
                               << ") was taken for a kidney";
    if (std::abs(d.lateral_mm + 30) < 4 && std::abs(d.depth_mm - 70) < 4) {
      ++kidney;
      EXPECT_GT(d.border_contrast, organ_appearance("kidney").min_border_contrast);
      EXPECT_GT(d.area_mm2, 600);  // the cortex and the filled-in sinus
    }
  }
  EXPECT_EQ(kidney, 1);
}
