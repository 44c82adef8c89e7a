// Patient — the parametric virtual patient drawn from a seed: habitus, torso size, skeleton (vertebrae,
// ribs, pelvis, sacrum), organs as analytic ellipsoids/tubes with tissue labels and respiratory gains, the
// skin landmarks of every landmark code in tools.json, and behaviour traits (compliance, fidgeting, tissue
// stiffness). Body frame: x = patient's left, y = cranial, z = anterior; origin on the torso axis at the
// level of the pubic symphysis; metres. The same seed always gives the same patient.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "sim/anatomy.h"
#include "sim/geometry.h"
#include "sim/tissue.h"

namespace russ::sim {

enum class Position { Supine, Prone, LeftLateral, RightLateral };
// Where a kidney is: in its renal fossa (the usual case), absent (removed at nephrectomy, or never formed:
// renal agenesis) or ectopic in the pelvis (a pelvic kidney that did not ascend).
enum class KidneyPlace { Fossa, Absent, Pelvic };
const char* position_name(Position p);
Position position_from_name(const std::string& name);  // throws russ::Error

struct Shape {
  Ellipsoid e;
  Tissue tissue = Tissue::Viscera;
  Organ organ = Organ::None;
  int priority = 0;          // higher paints over lower where shapes overlap
  double resp_gain = 0.0;    // fraction of the diaphragm's craniocaudal excursion this shape follows
  double spread = 0.0;       // craniocaudal shift (m) when the patient raises the arms (ribs only)
  bool obscuring = false;    // the bowel-gas pocket of the obscured-target case
  bool fixed = false;        // ... that stays when the patient changes position (the hidden-target case)
};

struct PatientTraits {
  double height_scale = 1.0;     // vertebral levels scale with it
  double habitus = 0.3;          // 0 slim … 1 obese
  double fat_m = 0.015;          // subcutaneous fat
  double stiffness_n_per_mm = 1.2;  // probe indentation = force / stiffness
  double conformity_mm = 4.0;       // skin gap the tissue still closes around a convex face
  double resp_free_m = 0.018;    // diaphragm excursion, quiet breathing (1.8 ± 0.3 cm)
  double resp_deep_m = 0.045;    // deep-inspiration excursion at breath hold (4–6 cm)
  double resp_period_s = 4.0;
  double hold_endurance_s = 30;  // longest breath hold this patient manages
  double breath_hold_fail_p = 0.15;  // probability the first breath-hold request is not followed
  double move_p = 0.1;           // probability of moving during one sweep (before a hold-still request)
  bool gas_obscures_target = false;  // a bowel-gas pocket sits over the target until the position changes
  double bed_offset_x = 0, bed_offset_y = 0, bed_yaw = 0;  // where the patient lies on the bed
};

class Patient {
 public:
  static Patient generate(uint64_t seed);

  uint64_t seed() const { return seed_; }
  const PatientTraits& traits() const { return traits_; }
  const Torso& torso() const { return torso_; }
  const std::vector<Shape>& shapes() const { return shapes_; }
  // Skin landmarks in body coordinates, keyed by the tools.json landmark code.
  const std::map<std::string, Vec3>& landmarks() const { return landmarks_; }
  const Vec3& landmark(const std::string& code) const;  // throws with the known codes
  // Centre of an organ (union of its shapes' centres weighted by volume), body coordinates, expiration.
  Vec3 organ_center(Organ o) const;
  double vertebra_y(const std::string& level) const;  // "T12", "L3", "S1", ...

  // Pose of the body frame in the world (robot base; bed top z = 0, head toward +x) for a position.
  Rigid body_to_world(Position p) const;

  // Adds a bowel-gas sheet between `target` and the nearest skin reachable in `p` (the obscured-target case).
  // A gas pocket between the target and the nearest free skin in position p. `fixed`: a larger pocket that
  // does not move away when the position changes (bone targets: air trapped under a dressing on the skin).
  void add_obscuring_gas(Organ target, Position p, bool fixed = false);
  void remove_obscuring_gas();
  // The patient has just voided: the bladder collapses to a slit of about 2 mL behind the pubis, smaller in
  // every plane than the 800 mm2 a visualised bladder needs (the genuinely empty bladder of the guideline).
  void empty_bladder();
  // The right kidney is not in its fossa, which echogenic retroperitoneal fat fills (the kidney's perirenal
  // fat ellipsoid, no longer labelled kidney; the hepatorenal recess stays). Absent: the kidney is gone.
  // Pelvic: a smaller (0.85x), malrotated kidney (hilum anterior) that does not move with respiration, in
  // front of the right sacral ala beside the iliac vessels, far below every flank window.
  void displace_right_kidney(KidneyPlace where);

 private:
  uint64_t seed_ = 0;
  PatientTraits traits_;
  Torso torso_;
  std::vector<Shape> shapes_;
  std::map<std::string, Vec3> landmarks_;
  std::map<std::string, double> levels_;
};

// Every landmark code the simulator places (equals the tools.json plan_trajectory.start enum).
const std::vector<std::string>& landmark_codes();

}  // namespace russ::sim
