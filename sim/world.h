// World — the simulated examination room around one patient: the clock, respiration (free breathing,
// breath hold on instruction, holds that fail or end early), the patient's position on the bed, spoken
// instructions and their answers, and spontaneous movement. Deterministic per seed: every random draw comes
// from the world's own stream in call order. Rare per-examination events come from a second stream keyed by
// (seed, target) so that they are independent across guidelines: a restless patient who cannot keep still
// even when asked (6 %; they fidget by a few millimetres), a patient who does not manage to turn face down at the first request (12 %), and
// a target hidden by a fixed gas-filled loop or, over the spine, air trapped under a dressing (1 %; the
// pocket covers the approach of the initial position only — for bone targets the prone one — so it hides
// the target for the whole examination when the guideline never changes position, but not, e.g., a right
// kidney the guideline turns onto the left side to scan through the liver), an empty bladder (5 % of
// bladder examinations: the patient has just voided) or a right kidney that is not in its fossa (1.5 % of
// right-kidney examinations: absent after nephrectomy or agenesis, 1 %, or ectopic in the pelvis, 0.5 %) —
// the examinations that genuinely fail — and bowel gas over targets seen through bowel (7 %, cleared by a
// change of position).
#pragma once

#include <cstdint>
#include <string>

#include "sim/patient.h"
#include "sim/random.h"

namespace russ::sim {

enum class Instruction { BreathHold, BreatheNormally, HoldStill, TurnLeft, TurnRight, LieSupine, LieProne, ArmsUp };
Instruction instruction_from_name(const std::string& name);  // catalog names; throws russ::Error

struct PatientReply {
  bool complied = true;
  bool breath_held = false;   // holding now
  Position position = Position::Supine;
  std::string words;          // what the patient says / does, one sentence
};

class World {
 public:
  World(uint64_t seed, Position initial, Organ target);

  const Patient& patient() const { return patient_; }
  uint64_t seed() const { return seed_; }
  Organ target() const { return target_; }
  double time() const { return time_; }
  void advance(double dt) { time_ += dt; }

  Position position() const { return position_; }
  // World pose of the body frame now (position on the bed plus any movement the patient made).
  Rigid body_pose() const;
  // Caudal displacement (m) of a shape with respiratory gain 1 at time t.
  double resp_shift(double t) const;
  bool holding_breath(double t) const { return hold_ && t >= hold_start_ && t <= hold_until_; }
  double hold_until() const { return hold_until_; }
  bool arms_up() const { return arms_up_; }
  bool restless() const { return restless_; }
  bool target_hidden() const { return hidden_; }
  bool bladder_empty() const { return empty_bladder_; }
  KidneyPlace right_kidney() const { return right_kidney_; }

  PatientReply instruct(Instruction ins, double duration_s);
  // Whether the patient moves during a sweep of `frames` frames: the frame index at which, or -1.
  int draw_movement(int frames);
  // The patient shifts on the bed (a few mm to a centimetre and a half).
  void apply_movement();

 private:
  uint64_t seed_;
  Patient patient_;
  Organ target_;
  Rng rng_;
  double time_ = 0;
  Position position_;
  Position initial_;
  bool hold_ = false;
  double hold_start_ = 0, hold_until_ = 0;
  int hold_requests_ = 0;
  bool arms_up_ = false;
  double move_p_;
  Rigid moved_ = {};
  Rng exam_rng_;               // per-examination rare events (see above)
  bool restless_ = false;
  bool hidden_ = false;
  bool prone_refusal_ = false;
  bool empty_bladder_ = false;
  KidneyPlace right_kidney_ = KidneyPlace::Fossa;
  int prone_requests_ = 0;
};

}  // namespace russ::sim
