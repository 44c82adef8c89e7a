// Tests of the virtual patient and scanner: every catalog landmark and organ exists with plausible
// geometry, frames are deterministic per seed, bone and gas cast shadows, an uncoupled probe sees nothing,
// breath hold moves the gallbladder caudally, an empty bladder comes at its documented rate and cannot be
// visualised, a right kidney is outside its fossa (absent or pelvic) at its documented rate, the camera sees
// the body above the bed.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "sim/rgbd.h"
#include "sim/ultrasound.h"
#include "sim/world.h"

using namespace russ::sim;

namespace {
constexpr double kPi = 3.14159265358979;

// Probe on the skin at (y, phi) along the inward normal; array along the body axis when longitudinal.
Rigid probe_at(const World& w, double y, double phi, bool longitudinal, double lift_m = 0) {
  const Torso& T = w.patient().torso();
  const Rigid B = w.body_pose();
  const Vec3 p = B.apply(T.surface(y, phi)), n = B.rotate(T.normal(y, phi)), ax = B.rotate(Vec3::UnitY());
  Rigid r;
  r.R.col(2) = -n;
  r.R.col(0) = longitudinal ? Vec3((ax + n * n.dot(ax)).normalized()) : Vec3((-n).cross(ax).normalized());
  r.R.col(1) = r.R.col(2).cross(r.R.col(0));
  r.t = p + n * lift_m;
  return r;
}
double mean_line(const SimFrame& f, int line, int k0, int k1) {
  double s = 0;
  for (int k = k0; k < k1; ++k) s += f.at(line, k);
  return s / (k1 - k0);
}
}  // namespace

TEST(Patient, HasEveryCatalogLandmarkOnTheSkin) {
  for (uint64_t seed : {0ULL, 7ULL, 123ULL}) {
    const Patient P = Patient::generate(seed);
    for (const std::string& code : landmark_codes()) {
      const Vec3& p = P.landmark(code);
      EXPECT_NEAR(P.torso().radius_norm(p), 1.0, 1e-9) << code;
      EXPECT_GE(p.y(), P.torso().y0) << code;
      EXPECT_LE(p.y(), P.torso().y1) << code;
    }
    EXPECT_LT(P.landmark("umbilicus").y(), P.landmark("xiphoid_process").y());
    EXPECT_LT(P.landmark("l5_spinous").y(), P.landmark("t12_spinous").y());
    EXPECT_LT(P.landmark("right_costal_margin").x(), 0);  // patient's right is -x
    EXPECT_GT(P.landmark("left_12th_rib_tip").x(), 0);
  }
}

TEST(Patient, EveryCatalogOrganExistsWithRealisticDepth) {
  const Patient P = Patient::generate(3);
  for (const std::string& o : catalog_organs()) {
    for (const char* side : {"left", "right"}) {
      const Organ organ = organ_from_catalog(o, side);
      const Vec3 c = P.organ_center(organ);
      EXPECT_LT(P.torso().radius_norm(c), 1.0) << o << " lies inside the torso";
      const double depth = P.torso().depth_below_skin(c);
      EXPECT_GT(depth, 0.01) << o;
      EXPECT_LT(depth, 0.16) << o;
    }
  }
  // Kidney centre 5-9 cm from the back skin (anchors §5.2); right kidney lower than the left.
  const Vec3 kr = P.organ_center(Organ::KidneyRight), kl = P.organ_center(Organ::KidneyLeft);
  EXPECT_GT(kr.z() + P.torso().b, 0.04);
  EXPECT_LT(kr.z() + P.torso().b, 0.11);
  EXPECT_LT(kr.y(), kl.y() + 0.02);
}

TEST(Patient, TheGastricAntrumLiesInTheEpigastriumAcrossTheMidline) {
  // The antrum is imaged in a sagittal to right-parasagittal epigastric plane: its centre lies within 1.5 cm
  // of the midline and it reaches right of the midline (x is the patient's left), anterior to the aorta.
  for (uint64_t seed = 0; seed < 8; ++seed) {
    const Patient P = Patient::generate(seed);
    const Vec3 c = P.organ_center(Organ::Stomach);
    EXPECT_LT(std::abs(c.x()), 0.015) << seed;
    EXPECT_GT(c.z(), P.organ_center(Organ::Aorta).z()) << seed;
    bool crosses = false;
    for (const Shape& sh : P.shapes())
      if (sh.organ == Organ::Stomach) crosses |= sh.e.contains(Vec3(-0.015, sh.e.center.y(), sh.e.center.z()));
    EXPECT_TRUE(crosses) << seed;
  }
}

TEST(Patient, SameSeedSamePatientDifferentSeedDifferentPatient) {
  const Patient a = Patient::generate(11), b = Patient::generate(11), c = Patient::generate(12);
  EXPECT_EQ(a.torso().a, b.torso().a);
  EXPECT_EQ(a.landmark("umbilicus"), b.landmark("umbilicus"));
  EXPECT_NE(a.torso().a, c.torso().a);
}

TEST(Ultrasound, FramesAreDeterministicAndReadAsTissue) {
  World w1(5, Position::Supine, Organ::Liver), w2(5, Position::Supine, Organ::Liver);
  const double y = w1.patient().landmark("umbilicus").y() + 0.03;
  const SimFrame a = render_frame(w1, probe_at(w1, y, kPi, false), 20.0), b = render_frame(w2, probe_at(w2, y, kPi, false), 20.0);
  ASSERT_EQ(a.bmode.size(), size_t(128 * 256));
  EXPECT_EQ(a.bmode, b.bmode);
  int coupled = 0;
  for (auto c : a.line_contact) coupled += c;
  EXPECT_GT(coupled, 100);  // 20 N couples most of the face even on a firm patient
  EXPECT_GT(mean_line(a, 64, 40, 120), 0.25);  // tissue, not black
}

TEST(Ultrasound, BoneCastsAnAcousticShadow) {
  // Prone patient, probe transverse over a lumbar spinous process: the centre line ends in a shadow.
  World w(2, Position::Prone, Organ::LumbarSpine);
  const SimFrame f = render_frame(w, probe_at(w, w.patient().vertebra_y("L3"), 0.0, false), 8.0);
  int bone_line_samples = 0;
  for (int k = 0; k < 256; ++k) bone_line_samples += f.tissue[f.index(64, k)] == uint8_t(Tissue::Bone);
  ASSERT_GT(bone_line_samples, 0);
  int first_bone = 0;
  while (f.tissue[f.index(64, first_bone)] != uint8_t(Tissue::Bone)) ++first_bone;
  const int below = std::min(255, first_bone + 40);
  EXPECT_LT(f.transmit[f.index(64, below)], 1e-6f);  // below -60 dB
  EXPECT_LT(mean_line(f, 64, below, std::min(256, below + 60)), 0.08);
}

TEST(Ultrasound, AirGapGivesADarkImage) {
  World w(4, Position::Supine, Organ::Liver);
  const double y = w.patient().landmark("umbilicus").y();
  const SimFrame lifted = render_frame(w, probe_at(w, y, kPi, false, 0.02), 8.0);  // 2 cm above the skin
  int coupled = 0;
  for (auto c : lifted.line_contact) coupled += c;
  EXPECT_EQ(coupled, 0);
  for (int line : {10, 64, 120}) EXPECT_LT(mean_line(lifted, line, 40, 256), 0.02);
}

TEST(Ultrasound, MoreForceCouplesMoreScanlines) {
  World w(9, Position::Supine, Organ::Liver);
  const Rigid p = probe_at(w, w.patient().landmark("umbilicus").y() + 0.02, kPi, false);
  auto coupled = [&](double F) {
    int c = 0;
    for (auto v : render_frame(w, p, F).line_contact) c += v;
    return c;
  };
  EXPECT_LE(coupled(1.0), coupled(15.0));
}

TEST(World, BreathHoldMovesTheGallbladderCaudally) {
  World w(6, Position::Supine, Organ::Gallbladder);
  const double free = w.resp_shift(w.time());
  int held = 0;
  for (int i = 0; i < 10 && !held; ++i) held = w.instruct(Instruction::BreathHold, 20).breath_held;
  ASSERT_TRUE(held);
  EXPECT_GT(w.resp_shift(w.time()), free);
  EXPECT_GE(w.resp_shift(w.time()), 0.038);
  w.advance(60);
  EXPECT_FALSE(w.holding_breath(w.time()));
}

// Largest bladder section over transverse midline frames from just above the pubis to 9 cm above it.
static double largest_bladder_section_mm2(const World& w) {
  double best = 0;
  for (double y = 0.0; y <= 0.09; y += 0.005)
    best = std::max(best, organ_section(render_frame(w, probe_at(w, y, kPi, false), 5.0), Organ::Bladder).area_mm2);
  return best;
}

TEST(World, TheBladderIsEmptyInFivePercentOfBladderExaminationsOnly) {
  // The documented rate (world.h): 5 % of bladder examinations, drawn per (seed, target), never for another
  // target. 2000 examinations: 100 expected, sigma 9.7.
  int empty = 0, other = 0;
  for (uint64_t s = 0; s < 2000; ++s) {
    empty += World(s, Position::Supine, Organ::Bladder).bladder_empty();
    if (s < 500) other += World(s, Position::Supine, Organ::Aorta).bladder_empty() + World(s, Position::Supine, Organ::Sacrum).bladder_empty();
  }
  EXPECT_GE(empty, 70);
  EXPECT_LE(empty, 130);
  EXPECT_EQ(other, 0);
}

TEST(World, AnEmptyBladderShowsNoSectionAVisualisedBladderNeeds) {
  uint64_t seed = 0;
  while (!World(seed, Position::Supine, Organ::Bladder).bladder_empty()) ++seed;
  const World empty(seed, Position::Supine, Organ::Bladder);
  const World full(seed, Position::Supine, Organ::Liver);  // the same patient in another examination
  EXPECT_LT(largest_bladder_section_mm2(empty), visibility_min_area_mm2(Organ::Bladder) / 2);
  EXPECT_GT(largest_bladder_section_mm2(full), 2 * visibility_min_area_mm2(Organ::Bladder));
}

TEST(World, TheRightKidneyIsOutsideItsFossaInOneAndAHalfPercentOfRightKidneyExaminationsOnly) {
  // The documented rates (world.h): absent in 1 %, pelvic in 0.5 % of right-kidney examinations, drawn per
  // (seed, target), never for another target. 2000 examinations: 20 absent (sigma 4.4), 10 pelvic (sigma 3.2).
  int absent = 0, pelvic = 0, other = 0;
  for (uint64_t s = 0; s < 2000; ++s) {
    const KidneyPlace k = World(s, Position::Supine, Organ::KidneyRight).right_kidney();
    absent += k == KidneyPlace::Absent;
    pelvic += k == KidneyPlace::Pelvic;
    if (s < 500)
      other += (World(s, Position::Supine, Organ::KidneyLeft).right_kidney() != KidneyPlace::Fossa) +
               (World(s, Position::Supine, Organ::HepatorenalRecess).right_kidney() != KidneyPlace::Fossa);
  }
  EXPECT_GE(absent, 8);
  EXPECT_LE(absent, 34);
  EXPECT_GE(pelvic, 2);
  EXPECT_LE(pelvic, 20);
  EXPECT_EQ(other, 0);
}

TEST(World, AnAbsentRightKidneyLeavesNoKidneyAndAPelvicOneLiesBelowTheIliacCrests) {
  auto first = [](KidneyPlace where) {
    uint64_t s = 0;
    while (World(s, Position::Supine, Organ::KidneyRight).right_kidney() != where) ++s;
    return s;
  };
  auto kidney_tissue = [](const World& w) {
    int n = 0;
    for (const Shape& sh : w.patient().shapes()) n += sh.organ == Organ::KidneyRight && sh.tissue == Tissue::Kidney;
    return n;
  };
  const World absent(first(KidneyPlace::Absent), Position::Supine, Organ::KidneyRight);
  EXPECT_EQ(kidney_tissue(absent), 0);
  const uint64_t ps = first(KidneyPlace::Pelvic);
  const World pelvic(ps, Position::Supine, Organ::KidneyRight), usual(ps, Position::Supine, Organ::Liver);
  EXPECT_EQ(kidney_tissue(pelvic), 1);
  EXPECT_EQ(kidney_tissue(usual), 1);
  // The usual right kidney lies at L1–L3; the pelvic one below L5, the level of the iliac crests.
  EXPECT_GT(usual.patient().organ_center(Organ::KidneyRight).y(), usual.patient().vertebra_y("L4"));
  EXPECT_LT(pelvic.patient().organ_center(Organ::KidneyRight).y(), pelvic.patient().vertebra_y("L5"));
}

TEST(Rgbd, CameraSeesTheBodyAboveTheBed) {
  World w(1, Position::Supine, Organ::Liver);
  Rigid cam;
  cam.R << 0, -1, 0, -1, 0, 0, 0, 0, -1;
  cam.t = Vec3(0.08, 0, 0.75);
  const DepthImage d = capture_depth(w, cam, {}, 1);
  ASSERT_GT(d.points.size(), 5000u);
  double zmin = 1e9;
  for (const Vec3& p : d.points) zmin = std::min(zmin, p.z());
  // Closest point is the anterior abdomen: camera height minus the body thickness.
  EXPECT_NEAR(zmin, 0.75 - 2 * w.patient().torso().b, 0.02);
}
