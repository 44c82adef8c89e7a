// Confidence map (Karamalis random walk): solves the Dirichlet system to machine precision (and like the reference
// sparse LDLᵀ), falls with
// depth, collapses below a strong reflector (shadow) and in uncoupled scanlines (air gap), and the contact
// metrics see both.
#include <gtest/gtest.h>

#include <cmath>

#include "common/error.h"
#include "agent/confidence_map.h"
#include "sim/random.h"

using namespace russ::rt;

namespace {
constexpr int N = 128, S = 256;
// Speckled soft tissue with attenuation; `shadow` lines get a bone surface at sample 80 and nothing below,
// `air` lines get a ring-down and nothing below.
std::vector<float> phantom(int shadow0 = -1, int shadow1 = -1, int air0 = -1, int air1 = -1) {
  std::vector<float> img(size_t(N) * S);
  russ::sim::Rng rng(42);
  for (int i = 0; i < N; ++i)
    for (int k = 0; k < S; ++k) {
      float v = float(0.45 + 0.12 * rng.normal()) * float(std::exp(-k / 400.0));
      if (i >= shadow0 && i < shadow1) v = k < 80 ? v : (k < 83 ? 1.0f : 0.0f);
      if (i >= air0 && i < air1) v = k < 12 ? (k % 4 < 2 ? 0.9f : 0.3f) : 0.0f;
      img[size_t(i) * S + k] = std::max(0.f, std::min(1.f, v));
    }
  return img;
}
double mean_rows(const ConfidenceMap& m, int i0, int i1, int k0, int k1) {
  double s = 0;
  for (int i = i0; i < i1; ++i)
    for (int k = k0; k < k1; ++k) s += m.at(i, k);
  return s / ((i1 - i0) * (k1 - k0));
}
}  // namespace

TEST(ConfidenceMap, SolvesTheSystemToMachinePrecision) {
  for (int nb : {4, 8}) {
    ConfidenceParams p;
    p.neighbours = nb;
    const ConfidenceMap m = confidence_map(phantom(), N, S, p);
    EXPECT_LT(m.residual, 1e-10) << nb << " neighbours";
    for (float v : m.value) {
      EXPECT_GE(v, 0.f);
      EXPECT_LE(v, 1.f);
    }
  }
}

TEST(ConfidenceMap, GridCholeskyGivesTheReferenceSolversMap) {
  // The fast solver and Eigen's SimplicialLDLT on the same system (a phantom with a shadow and an air gap,
  // so sinks are pinned inside the grid too).
  const std::vector<float> img = phantom(20, 40, 90, 110);
  for (int nb : {4, 8}) {
    ConfidenceParams fast, ref;
    fast.neighbours = ref.neighbours = nb;
    ref.reference_solver = true;
    const ConfidenceMap a = confidence_map(img, N, S, fast), b = confidence_map(img, N, S, ref);
    ASSERT_EQ(a.value.size(), b.value.size());
    double worst = 0;
    for (size_t i = 0; i < a.value.size(); ++i) worst = std::max(worst, double(std::abs(a.value[i] - b.value[i])));
    EXPECT_LT(worst, 1e-6) << nb << " neighbours";
    EXPECT_LT(a.residual, 1e-10);
  }
}

TEST(ConfidenceMap, FallsWithDepth) {
  const ConfidenceMap m = confidence_map(phantom(), N, S);
  double prev = 2;
  for (int band = 0; band < 8; ++band) {
    const double v = mean_rows(m, 0, N, band * 32, band * 32 + 32);
    EXPECT_LT(v, prev) << "band " << band;
    prev = v;
  }
  EXPECT_GT(mean_rows(m, 0, N, 0, 16), 0.9);
  EXPECT_LT(mean_rows(m, 0, N, 224, 256), 0.2);
}

TEST(ConfidenceMap, CollapsesBelowAShadowingReflector) {
  const ConfidenceMap clear = confidence_map(phantom(), N, S);
  const ConfidenceMap shadow = confidence_map(phantom(40, 80), N, S);
  const double below = mean_rows(shadow, 45, 75, 100, 200), ref = mean_rows(clear, 45, 75, 100, 200);
  EXPECT_LT(below, 0.05);
  EXPECT_GT(ref, 0.3);
  // Far beside the shadow the walkers still reach the transducer.
  EXPECT_GT(mean_rows(shadow, 100, 128, 100, 200), below + 0.15);
}

TEST(ConfidenceMap, CollapsesUnderAnAirGapAndTheContactMetricsSeeIt) {
  const double fov = 70 * 3.14159265 / 180, depth = 0.16;
  const ConfidenceMap good = confidence_map(phantom(), N, S);
  const ConfidenceMap gap = confidence_map(phantom(-1, -1, 0, 48), N, S);  // left 48 lines uncoupled
  EXPECT_LT(mean_rows(gap, 5, 40, 30, 200), 0.05);
  const ContactMetrics mg = contact_metrics(good, fov, depth), mp = contact_metrics(gap, fov, depth);
  EXPECT_GT(mg.mean_confidence, mp.mean_confidence + 0.15);
  EXPECT_GT(mg.coupled_fraction, 0.95);
  EXPECT_LT(mp.coupled_fraction, 0.75);
  // The confident side is +x (the coupled lines): the barycentre moves toward it.
  EXPECT_GT(mp.barycentre_rad, mg.barycentre_rad + 0.05);
}

TEST(ConfidenceMap, RejectsAMismatchedImage) {
  EXPECT_THROW(confidence_map(std::vector<float>(100, 0.5f), N, S), russ::Error);
}
