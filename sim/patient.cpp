// Generation of the parametric virtual patient: skeleton, organs, landmarks and traits from one seed.
// Anatomical numbers: shared/research/us_sim_anchors.md §5 (sizes, depths, respiratory excursion).
#include "sim/patient.h"

#include <algorithm>
#include <cmath>

#include "common/error.h"
#include "common/text.h"
#include "sim/random.h"

namespace russ::sim {

namespace {
constexpr double kPi = 3.14159265358979323846;

// Vertebral body centre heights above the pubic symphysis for a 1.0-scale patient (lumbar 3.5 cm per level,
// thoracic 2.5 cm per level).
const std::pair<const char*, double> kLevels[] = {
    {"S1", 0.085}, {"L5", 0.12}, {"L4", 0.155}, {"L3", 0.19}, {"L2", 0.225}, {"L1", 0.26}, {"T12", 0.29},
    {"T11", 0.315}, {"T10", 0.34}, {"T9", 0.365}, {"T8", 0.39}, {"T7", 0.415}, {"T6", 0.44}, {"T5", 0.465},
    {"T4", 0.49}};

struct RibSpec {
  int k;
  double u_end;        // angular extent from the posterior midline, fraction of pi
  double cartilage_from;  // fraction of pi after which the rib is costal cartilage (> u_end: none)
};
const RibSpec kRibs[] = {{5, 0.97, 0.86}, {6, 0.97, 0.84}, {7, 0.95, 0.78}, {8, 0.90, 0.74},
                         {9, 0.86, 0.72}, {10, 0.82, 0.70}, {11, 0.60, 2.0}, {12, 0.42, 2.0}};
constexpr double kRibDrop = 0.10;  // craniocaudal descent of a rib from its head to the anterior midline

}  // namespace

const char* position_name(Position p) {
  switch (p) {
    case Position::Supine: return "supine";
    case Position::Prone: return "prone";
    case Position::LeftLateral: return "left_lateral";
    case Position::RightLateral: return "right_lateral";
  }
  return "?";
}

Position position_from_name(const std::string& n) {
  if (n == "supine") return Position::Supine;
  if (n == "prone") return Position::Prone;
  if (n == "left_lateral") return Position::LeftLateral;
  if (n == "right_lateral") return Position::RightLateral;
  fail("unknown patient position '" + n + "'", "use supine, prone, left_lateral or right_lateral");
}

const std::vector<std::string>& landmark_codes() {
  static const std::vector<std::string> v = {
      "xiphoid_process", "epigastrium", "umbilicus", "pubic_symphysis", "t6_spinous", "t10_spinous",
      "t12_spinous", "l1_spinous", "l3_spinous", "l5_spinous", "sacral_hiatus", "right_costal_margin",
      "left_costal_margin", "right_12th_rib_tip", "left_12th_rib_tip", "right_paravertebral_t12",
      "left_paravertebral_t12", "right_asis", "left_asis", "right_iliac_crest", "left_iliac_crest",
      "right_inguinal_midpoint", "left_inguinal_midpoint", "right_midaxillary_rib8", "left_midaxillary_rib8",
      "right_midaxillary_rib11", "left_midaxillary_rib11"};
  return v;
}

const Vec3& Patient::landmark(const std::string& code) const {
  auto it = landmarks_.find(code);
  if (it == landmarks_.end()) fail("unknown landmark '" + code + "'", text::did_you_mean(code, landmark_codes()));
  return it->second;
}

double Patient::vertebra_y(const std::string& level) const {
  auto it = levels_.find(level);
  if (it == levels_.end()) fail("unknown vertebral level '" + level + "'", "use S1, L5 … L1, T12 … T4");
  return it->second;
}

Vec3 Patient::organ_center(Organ o) const {
  Vec3 sum = Vec3::Zero();
  double w = 0;
  for (const Shape& s : shapes_) {
    if (s.organ != o || s.tissue == Tissue::Gas) continue;
    const double v = s.e.radii.prod();
    sum += v * s.e.center;
    w += v;
  }
  if (w == 0) fail(std::string("the patient has no ") + organ_name(o));
  return sum / w;
}

Rigid Patient::body_to_world(Position p) const {
  // Columns: where body x (left), y (cranial), z (anterior) point in the world (x along the bed, z up).
  Mat3 R;
  double half_height = torso_.b;
  switch (p) {
    case Position::Supine: R << 0, 1, 0, -1, 0, 0, 0, 0, 1; break;
    case Position::Prone: R << 0, 1, 0, 1, 0, 0, 0, 0, -1; break;
    case Position::LeftLateral: R << 0, 1, 0, 0, 0, -1, -1, 0, 0; half_height = torso_.a; break;
    case Position::RightLateral: R << 0, 1, 0, 0, 0, 1, 1, 0, 0; half_height = torso_.a; break;
  }
  Rigid T;
  T.R = axis_angle(Vec3::UnitZ(), traits_.bed_yaw) * R;
  // The torso's pubic end lies 0.25 m toward the foot of the bed from the bed centre.
  T.t = Vec3(-0.25 + traits_.bed_offset_x, traits_.bed_offset_y, half_height);
  return T;
}

Patient Patient::generate(uint64_t seed) {
  Patient P;
  P.seed_ = seed;
  Rng rng(seed);
  PatientTraits& tr = P.traits_;
  tr.height_scale = rng.clamped_normal(1.0, 0.045, 0.9, 1.1);
  tr.habitus = std::pow(rng.uniform(), 1.3);
  const double s = tr.height_scale, h = tr.habitus;
  tr.fat_m = 0.008 + 0.028 * h + rng.uniform(0, 0.004);
  Torso& T = P.torso_;
  T.a = (0.135 + 0.06 * h) * (0.96 + 0.04 * s) + rng.normal(0, 0.004);
  T.b = 0.095 + 0.045 * h + rng.normal(0, 0.004);
  T.y0 = -0.07 * s;
  T.y1 = 0.60 * s;
  // Contact: indentation = force / stiffness; the skin closes gaps up to `conformity`. About 22 % of
  // patients couple poorly (firm tissue, little conformity): at a nominal 5–10 N the outer scanlines of the
  // convex face lift off, and only more force brings them back.
  const bool firm = rng.uniform() < 0.22;
  tr.stiffness_n_per_mm = firm ? rng.uniform(2.6, 3.4) : rng.uniform(0.9, 1.5);
  tr.conformity_mm = firm ? rng.uniform(1.0, 2.0) : 5.0 + 2.5 * h + rng.uniform(0, 1.0);
  tr.resp_free_m = rng.clamped_normal(0.018, 0.003, 0.012, 0.025);
  tr.resp_deep_m = rng.clamped_normal(0.048, 0.006, 0.038, 0.06);
  tr.resp_period_s = rng.uniform(3.3, 5.0);
  tr.hold_endurance_s = rng.uniform(22, 45);
  tr.breath_hold_fail_p = 0.15;
  tr.move_p = rng.uniform() < 0.25 ? 0.30 : 0.04;
  tr.gas_obscures_target = rng.uniform() < 0.07;
  tr.bed_offset_x = rng.normal(0, 0.04);
  tr.bed_offset_y = rng.normal(0, 0.03);
  tr.bed_yaw = rng.normal(0, 0.03);

  // Vertebral levels with a patient-specific shift and per-level jitter.
  const double level_shift = rng.normal(0, 0.008);
  for (const auto& [name, y] : kLevels) P.levels_[name] = y * s + level_shift + rng.normal(0, 0.002);
  auto lvl = [&](const char* n) { return P.levels_.at(n); };

  const double fat = tr.fat_m;
  const double a = T.a, b = T.b;
  auto add = [&](const Ellipsoid& e, Tissue t, Organ o, int prio, double gain, double spread = 0) {
    P.shapes_.push_back({e, t, o, prio, gain, spread, false});
  };
  auto tube = [&](const std::vector<Vec3>& pts, double r, Tissue t, Organ o, int prio, double gain, double r2 = -1) {
    for (size_t i = 0; i + 1 < pts.size(); ++i) {
      const int pieces = std::max(1, static_cast<int>((pts[i + 1] - pts[i]).norm() / (3 * r)));
      for (int k = 0; k < pieces; ++k) {
        Vec3 p0 = pts[i] + (pts[i + 1] - pts[i]) * (double(k) / pieces);
        Vec3 p1 = pts[i] + (pts[i + 1] - pts[i]) * (double(k + 1) / pieces);
        add(Ellipsoid::segment(p0, p1, r, r2), t, o, prio, gain);
      }
    }
  };

  // --- Spine: vertebral bodies, laminae, spinous processes; sacrum.
  const double z_back = -b;
  const double z_spinous = z_back + 0.6 * fat + 0.014;
  const double z_lamina = z_spinous + 0.022;
  const double z_body = z_back + fat + 0.075 + 0.01 * h;
  for (const auto& [name, y0] : kLevels) {
    if (std::string(name) == "S1") continue;
    const double y = P.levels_[name];
    const bool lumbar = name[0] == 'L';
    const Organ o = lumbar ? Organ::LumbarSpine : Organ::ThoracicSpine;
    const double hh = lumbar ? 0.013 : 0.010;
    add(Ellipsoid::make(Vec3(0, y, z_body), Vec3(lumbar ? 0.024 : 0.018, hh, 0.017)), Tissue::Bone, o, 40, 0);
    add(Ellipsoid::make(Vec3(0, y, z_lamina), Vec3(lumbar ? 0.026 : 0.022, 0.008, 0.006)), Tissue::Bone, o, 40, 0);
    const double tip_drop = lumbar ? 0.006 : 0.016;
    add(Ellipsoid::segment(Vec3(0, y - tip_drop, z_spinous), Vec3(0, y, z_lamina), 0.005, 0.004), Tissue::Bone, o,
        40, 0);
  }
  {
    const Vec3 s1(0, lvl("S1"), z_body - 0.005), coccyx(0, 0.0, z_back + fat + 0.03);
    add(Ellipsoid::segment(s1, coccyx, 0.007, 0.045), Tissue::Bone, Organ::Sacrum, 40, 0);
    // Make the sacrum a plate: widest across the body (second radius along body x).
    Shape& sh = P.shapes_.back();
    const Vec3 ax = (coccyx - s1).normalized();
    Vec3 lat = Vec3::UnitX();
    Vec3 n = ax.cross(lat).normalized();
    sh.e.axes.col(0) = n;
    sh.e.axes.col(1) = lat;
    sh.e.axes.col(2) = ax;
  }
  // Paraspinal muscles.
  for (double sx : {-1.0, 1.0})
    add(Ellipsoid::make(Vec3(sx * 0.035, 0.25 * s, z_back + fat + 0.032), Vec3(0.026, 0.28 * s, 0.028)),
        Tissue::Muscle, Organ::Muscle, 5, 0);

  // --- Ribs 5–12 on both sides: tubes on an ellipse just inside the muscle layer, descending anteriorly.
  auto rib_point = [&](int k, double u, double sx) {
    const double depth = fat + 0.013 + 0.03 * std::pow(std::max(0.0, std::cos(u)), 2);
    const double ar = a - depth, br = b - depth;
    const double y = P.levels_["T" + std::to_string(k)] - kRibDrop * s * (u / kPi);
    return Vec3(sx * ar * std::sin(u), y, -br * std::cos(u));
  };
  for (double sx : {-1.0, 1.0}) {
    for (const RibSpec& r : kRibs) {
      const double u0 = 0.14 * kPi, u1 = r.u_end * kPi;
      const int n = 9;
      for (int i = 0; i < n; ++i) {
        const double ua = u0 + (u1 - u0) * i / n, ub = u0 + (u1 - u0) * (i + 1) / n;
        const bool cart = 0.5 * (ua + ub) > r.cartilage_from * kPi;
        add(Ellipsoid::segment(rib_point(r.k, ua, sx), rib_point(r.k, ub, sx), 0.004, 0.0065),
            cart ? Tissue::Cartilage : Tissue::Bone, Organ::Rib, 45, 0, (r.k - 8.5) * 0.004);
        // Orient the wider radius craniocaudally (ribs are flat bands).
        Shape& sh = P.shapes_.back();
        const Vec3 ax = sh.e.axes.col(2);
        Vec3 wide = (Vec3::UnitY() - ax * ax.y()).normalized();
        sh.e.axes.col(1) = wide;
        sh.e.axes.col(0) = wide.cross(ax);
      }
    }
  }
  // --- Pelvis: iliac wings (posterolateral plates up to the crest at L4) and pubic bone.
  for (double sx : {-1.0, 1.0}) {
    Mat3 A = axis_angle(Vec3::UnitY(), sx * 0.45);
    add(Ellipsoid::make(Vec3(sx * (a - fat - 0.045), lvl("L4") - 0.055, -0.15 * b), Vec3(0.006, 0.058, 0.6 * b), A),
        Tissue::Bone, Organ::Pelvis, 40, 0);
  }
  add(Ellipsoid::make(Vec3(0, -0.012, b - fat - 0.02), Vec3(0.06, 0.012, 0.012)), Tissue::Bone, Organ::Pelvis, 40, 0);

  // --- Lungs (air behind the lower ribs; bases follow the diaphragm).
  for (double sx : {-1.0, 1.0}) {
    // Lung bases at about the T9 level (the costophrenic recesses are not modelled), above the liver dome
    // and the spleen; they descend with inspiration like the organs below them.
    const double base = lvl("T9") + 0.03;
    add(Ellipsoid::make(Vec3(sx * 0.5 * a, base + 0.13, -0.1 * b), Vec3(0.42 * a, 0.13, 0.72 * b)), Tissue::Lung,
        Organ::Lung, 30, 1.0);
  }

  // --- Liver (right lobe + left lobe) with the portal vein; gallbladder under it.
  const double liver_gain = 1.0;
  const double y_liver = lvl("T10") - 0.01 + rng.normal(0, 0.006);
  add(Ellipsoid::make(Vec3(-0.42 * a, y_liver, 0.0), Vec3(0.5 * a, 0.078 + 0.01 * h, 0.72 * b),
                      axis_angle(Vec3::UnitZ(), 0.15)),
      Tissue::Liver, Organ::Liver, 10, liver_gain);
  add(Ellipsoid::make(Vec3(0.08 * a, y_liver + 0.015, 0.42 * b), Vec3(0.38 * a, 0.05, 0.34 * b)), Tissue::Liver,
      Organ::Liver, 10, liver_gain);
  const double z_ivc = z_body + 0.028;
  tube({Vec3(-0.004, lvl("L1") + 0.02, z_ivc + 0.02), Vec3(-0.045, lvl("T12") + 0.035, z_ivc + 0.03)}, 0.006,
       Tissue::Blood, Organ::PortalVein, 22, liver_gain);

  // Costal margin at the midclavicular line (|x| = a/2 on the anterior surface): lowest rib edge there.
  auto costal_margin_y = [&](double sx) {
    const double u_mcl = kPi - std::asin(0.5);
    double ymin = 1e9;
    for (const RibSpec& r : kRibs)
      if (r.u_end * kPi >= u_mcl) ymin = std::min(ymin, rib_point(r.k, u_mcl, sx).y() - 0.0065);
    return ymin;
  };
  const double y_cm_right = costal_margin_y(-1), y_cm_left = costal_margin_y(1);
  {
    // Fundus 1–3 cm cranial to the costal margin at end-expiration (only deep inspiration brings it below).
    const Vec3 fundus(-0.42 * a + rng.normal(0, 0.006), y_cm_right + rng.uniform(0.01, 0.03), 0.36 * b);
    const Vec3 neck = fundus + Vec3(0.02, 0.05, -0.04);
    const double len = rng.uniform(0.07, 0.095), width = rng.uniform(0.012, 0.016);
    const Vec3 ax = (neck - fundus).normalized();
    const Vec3 c = fundus + ax * (0.5 * len);
    Ellipsoid e = Ellipsoid::segment(c - ax * (0.5 * len - width), c + ax * (0.5 * len - width), width);
    add(e, Tissue::Bile, Organ::Gallbladder, 24, 0.95);
  }

  // --- Great vessels: aorta left of midline on the spine, IVC right; iliac arteries from the L4 bifurcation.
  const double z_ao = z_body + 0.017 + 0.013;
  tube({Vec3(0.012, lvl("T11"), z_ao), Vec3(0.012, lvl("L4") + 0.01, z_ao)}, 0.0105, Tissue::Blood, Organ::Aorta, 20,
       0.1);
  // IVC: an oval wider (2.4 cm) than deep (1.6 cm); the first radius runs along body z for a vertical tube.
  tube({Vec3(-0.022, lvl("L5"), z_ivc - 0.004), Vec3(-0.022, lvl("T10"), z_ivc)}, 0.008, Tissue::Blood, Organ::Ivc, 20,
       0.3, 0.012);
  {
    const Vec3 bif(0.008, lvl("L4") + 0.005, z_ao);
    for (double sx : {-1.0, 1.0})
      tube({bif, Vec3(sx * 0.045, lvl("S1") - 0.005, z_ao - 0.012), Vec3(sx * 0.075, 0.035, z_ao - 0.002)}, 0.0055,
           Tissue::Blood, sx < 0 ? Organ::IliacRight : Organ::IliacLeft, 21, 0);
  }

  // --- Kidneys (cortex, sinus, perirenal fat), hepatorenal and splenorenal recesses.
  const double z_kid = z_back + fat + 0.058 + 0.01 * h;
  const Vec3 kid_r(-(0.058 + 0.01 * h) + rng.normal(0, 0.005), lvl("L2") + 0.005 + rng.normal(0, 0.008), z_kid);
  const Vec3 kid_l((0.058 + 0.01 * h) + rng.normal(0, 0.005), lvl("L1") - 0.005 + rng.normal(0, 0.008), z_kid);
  for (int side = 0; side < 2; ++side) {
    const Vec3 c = side == 0 ? kid_r : kid_l;
    const double sx = side == 0 ? -1 : 1;
    const Mat3 A = axis_angle(Vec3::UnitZ(), sx * 0.25) * axis_angle(Vec3::UnitY(), sx * 0.35);
    const double L = rng.clamped_normal(0.053, 0.004, 0.045, 0.062);
    const Organ o = side == 0 ? Organ::KidneyRight : Organ::KidneyLeft;
    add(Ellipsoid::make(c, Vec3(0.031, L + 0.008, 0.026), A), Tissue::PerirenalFat, o, 12, 0.65);
    add(Ellipsoid::make(c, Vec3(0.025, L, 0.02), A), Tissue::Kidney, o, 13, 0.65);
    add(Ellipsoid::make(c + A * Vec3(-sx * 0.004, 0, 0), Vec3(0.009, 0.6 * L, 0.008), A), Tissue::RenalSinus, o, 14,
        0.65);
  }
  add(Ellipsoid::make(kid_r + Vec3(0.0, 0.035, 0.026), Vec3(0.022, 0.026, 0.0035), axis_angle(Vec3::UnitX(), -0.5)),
      Tissue::RecessFat, Organ::HepatorenalRecess, 16, 0.8);

  // --- Spleen (left posterolateral under ribs 9–11).
  const Vec3 spleen_c(a - fat - 0.05, lvl("T11") + rng.normal(0, 0.008), -0.15 * b);
  add(Ellipsoid::make(spleen_c, Vec3(0.028, 0.058, 0.042), axis_angle(Vec3::UnitZ(), -0.35)), Tissue::Spleen,
      Organ::Spleen, 11, 0.9);
  add(Ellipsoid::make(kid_l + Vec3(0.012, 0.035, 0.02), Vec3(0.02, 0.022, 0.0035), axis_angle(Vec3::UnitX(), -0.5)),
      Tissue::RecessFat, Organ::SplenorenalRecess, 16, 0.8);

  // --- Pancreas anterior to the aorta at L1–L2, splenic vein behind it.
  {
    const Vec3 c(0.015, lvl("L1") + 0.005, z_ao + 0.036);
    const Mat3 A = axis_angle(Vec3::UnitZ(), 0.25);
    add(Ellipsoid::make(c, Vec3(0.065, 0.016, 0.011), A), Tissue::Pancreas, Organ::Pancreas, 15, 0.35);
    const Vec3 ax = A.col(0);
    tube({c - ax * 0.05 + Vec3(0, 0, -0.014), c + ax * 0.06 + Vec3(0, 0, -0.014)}, 0.004, Tissue::Blood,
         Organ::SplenicVein, 19, 0.5);
  }
  // --- Stomach antrum (target-shaped: hypoechoic wall, echogenic content) below the left lobe, in the
  // epigastrium across the midline, its pyloric end 2-3 cm right of it (the antrum is imaged in a sagittal
  // to right-parasagittal epigastric plane; it used to lie 3 cm left, beside every such plane).
  {
    const Vec3 c(0.005, lvl("T10") - 0.07, b - fat - 0.04);
    const Mat3 A = axis_angle(Vec3::UnitZ(), 0.35);
    add(Ellipsoid::make(c, Vec3(0.038, 0.018, 0.016), A), Tissue::GutWall, Organ::Stomach, 17, 0.6);
    add(Ellipsoid::make(c, Vec3(0.032, 0.012, 0.010), A), Tissue::GutContent, Organ::Bowel, 18, 0.6);
  }
  // --- Bladder above the pubis (fill varies).
  {
    const double fill = rng.uniform(0.8, 1.15);
    add(Ellipsoid::make(Vec3(0, 0.04, 0.2 * b), Vec3(0.045, 0.035, 0.035) * fill), Tissue::Urine, Organ::Bladder, 20, 0);
  }
  // --- Sigmoid colon (left iliac fossa to midline) and appendix (McBurney's point).
  {
    const double zs = b - fat - 0.035;
    std::vector<Vec3> path = {Vec3(0.5 * a, 0.115 * s, zs - 0.01), Vec3(0.045, 0.095 * s, zs), Vec3(0.005, 0.085 * s, zs - 0.01)};
    tube(path, 0.012, Tissue::GutWall, Organ::SigmoidColon, 17, 0);
    tube(path, 0.0065, Tissue::GutContent, Organ::Bowel, 18, 0);
    const Vec3 mcb(-0.36 * a, 0.115 * s, b - fat - 0.03);
    tube({mcb + Vec3(0.008, 0.03, 0.002), mcb + Vec3(-0.004, -0.035, -0.006)}, 0.0035, Tissue::GutWall,
         Organ::Appendix, 23, 0);
  }
  // --- Bowel loops with gas in the flanks of the mid-abdomen.
  const int loops = 2 + static_cast<int>(rng.uniform() * 3);
  for (int i = 0; i < loops; ++i) {
    const double sx = rng.uniform() < 0.5 ? -1 : 1;
    const Vec3 c(sx * rng.uniform(0.35, 0.55) * a, rng.uniform(0.13, 0.2) * s, rng.uniform(0.15, 0.45) * b);
    add(Ellipsoid::make(c, Vec3(0.018, 0.018, 0.014)), Tissue::GutContent, Organ::Bowel, 8, 0.2);
    add(Ellipsoid::make(c + Vec3(0, 0, 0.006), Vec3(0.008, 0.008, 0.004)), Tissue::Gas, Organ::Bowel, 9, 0.2);
  }

  // --- Skin landmarks.
  auto& L = P.landmarks_;
  auto surf = [&](double y, double phi) { return T.surface(y, phi); };
  const double y_xiphoid = lvl("T7") - kRibDrop * s * 0.95 - 0.02 + rng.normal(0, 0.006);
  const double y_umb = 0.5 * (lvl("L3") + lvl("L4")) + rng.normal(0, 0.01);
  L["xiphoid_process"] = surf(y_xiphoid, kPi);
  L["umbilicus"] = surf(y_umb, kPi);
  L["epigastrium"] = surf(0.5 * (y_xiphoid + y_umb), kPi);
  L["pubic_symphysis"] = surf(0.0, kPi);
  L["t6_spinous"] = surf(lvl("T6") - 0.016, 0);
  L["t10_spinous"] = surf(lvl("T10") - 0.016, 0);
  L["t12_spinous"] = surf(lvl("T12") - 0.012, 0);
  L["l1_spinous"] = surf(lvl("L1") - 0.006, 0);
  L["l3_spinous"] = surf(lvl("L3") - 0.006, 0);
  L["l5_spinous"] = surf(lvl("L5") - 0.006, 0);
  L["sacral_hiatus"] = surf(0.028 * s, 0);
  for (int side = 0; side < 2; ++side) {
    const double sx = side == 0 ? -1 : 1;
    const std::string pre = side == 0 ? "right_" : "left_";
    L[pre + "costal_margin"] = surf(side == 0 ? y_cm_right : y_cm_left, sx * (kPi - std::asin(0.5)));
    const Vec3 tip = rib_point(12, 0.42 * kPi, sx);
    L[pre + "12th_rib_tip"] = surf(tip.y(), sx * 0.42 * kPi);
    L[pre + "paravertebral_t12"] = surf(lvl("T12"), sx * std::asin(0.04 / a));
    L[pre + "asis"] = surf(0.095 * s, sx * (kPi - std::asin(0.78)));
    L[pre + "iliac_crest"] = surf(lvl("L4") + 0.004, sx * kPi / 2);
    L[pre + "inguinal_midpoint"] = surf(0.04 * s, sx * (kPi - std::asin(0.45)));
    L[pre + "midaxillary_rib8"] = surf(rib_point(8, kPi / 2, sx).y(), sx * kPi / 2);
    L[pre + "midaxillary_rib11"] = surf(rib_point(11, kPi / 2, sx).y(), sx * kPi / 2);
  }
  return P;
}

void Patient::add_obscuring_gas(Organ target, Position p, bool fixed) {
  remove_obscuring_gas();
  if (organ_is_bone(target) && !fixed) return;
  const Vec3 c = organ_center(target);
  // Nearest skin point that is not against the bed in this position.
  const Rigid B = body_to_world(p);
  double best = 1e9;
  Vec3 skin = c;
  for (int i = 0; i < 72; ++i) {
    const double phi = -3.14159265358979 + i * (6.2831853 / 72);
    const Vec3 sp = torso_.surface(c.y(), phi);
    if (B.apply(sp).z() < 0.05) continue;
    const double d = (sp - c).norm();
    if (d < best) best = d, skin = sp;
  }
  const Vec3 dir = (skin - c).normalized();
  const Vec3 gc = c + dir * ((organ_is_bone(target) ? 0.97 : 0.45) * best);
  Vec3 helper = std::abs(dir.y()) < 0.9 ? Vec3::UnitY() : Vec3::UnitX();
  Mat3 A;
  A.col(2) = dir;
  A.col(0) = helper.cross(dir).normalized();
  A.col(1) = dir.cross(A.col(0));
  const Vec3 radii = fixed ? Vec3(0.08, 0.16, 0.008) : Vec3(0.045, 0.06, 0.008);
  shapes_.push_back({Ellipsoid::make(gc, radii, A), Tissue::Gas, Organ::Bowel, 35, 0.0, 0.0, true, fixed});
}

void Patient::empty_bladder() {
  for (Shape& sh : shapes_)
    if (sh.organ == Organ::Bladder)
      sh.e = Ellipsoid::make(sh.e.center + Vec3(0, -0.02, -0.01), Vec3(0.012, 0.008, 0.005), sh.e.axes);
}

void Patient::displace_right_kidney(KidneyPlace where) {
  if (where == KidneyPlace::Fossa) return;
  // The empty fossa fills with echogenic retroperitoneal fat (the perirenal fat, no longer the kidney's) and
  // the hepatic flexure of the colon, which falls into it: a loop of bowel content with gas in its lumen.
  std::vector<Shape> fossa;
  for (const Shape& sh : shapes_)
    if (sh.organ == Organ::KidneyRight && sh.tissue == Tissue::PerirenalFat) {
      Shape f = sh;
      f.organ = Organ::None;
      fossa.push_back(f);
      fossa.push_back({Ellipsoid::make(sh.e.center, Vec3(0.024, 0.035, 0.018), sh.e.axes), Tissue::GutContent,
                       Organ::Bowel, 13, sh.resp_gain});
      fossa.push_back({Ellipsoid::make(sh.e.center, Vec3(0.016, 0.028, 0.008), sh.e.axes), Tissue::Gas, Organ::Bowel,
                       14, sh.resp_gain});
    }
  if (where == KidneyPlace::Absent) {
    shapes_.erase(std::remove_if(shapes_.begin(), shapes_.end(),
                                 [](const Shape& s) { return s.organ == Organ::KidneyRight && s.tissue != Tissue::Gas; }),
                  shapes_.end());
    shapes_.insert(shapes_.end(), fossa.begin(), fossa.end());
    return;
  }
  const Vec3 from = organ_center(Organ::KidneyRight);
  const Vec3 sacrum = organ_center(Organ::Sacrum);
  const Vec3 to(-0.045, vertebra_y("S1") - 0.015, sacrum.z() + 0.045);
  const Mat3 R = axis_angle(Vec3::UnitY(), -1.5707963267948966);  // the medial hilum turns anterior
  for (Shape& sh : shapes_) {
    if (sh.organ != Organ::KidneyRight || sh.tissue == Tissue::Gas) continue;
    sh.e = Ellipsoid::make(to + R * (sh.e.center - from) * 0.85, sh.e.radii * 0.85, R * sh.e.axes);
    sh.resp_gain = 0;
  }
  shapes_.insert(shapes_.end(), fossa.begin(), fossa.end());
}

void Patient::remove_obscuring_gas() {
  shapes_.erase(std::remove_if(shapes_.begin(), shapes_.end(), [](const Shape& s) { return s.obscuring && !s.fixed; }),
                shapes_.end());
}

}  // namespace russ::sim
