// The simulated examination: respiration, instructions, movement (see world.h).
#include "sim/world.h"

#include <algorithm>
#include <cmath>

#include "common/error.h"
#include "sim/anatomy.h"

namespace russ::sim {

Instruction instruction_from_name(const std::string& n) {
  if (n == "breath_hold") return Instruction::BreathHold;
  if (n == "breathe_normally") return Instruction::BreatheNormally;
  if (n == "hold_still") return Instruction::HoldStill;
  if (n == "turn_left") return Instruction::TurnLeft;
  if (n == "turn_right") return Instruction::TurnRight;
  if (n == "lie_supine") return Instruction::LieSupine;
  if (n == "lie_prone") return Instruction::LieProne;
  if (n == "arms_up") return Instruction::ArmsUp;
  fail("unknown instruction '" + n + "'",
       "use breath_hold, breathe_normally, hold_still, turn_left, turn_right, lie_supine, lie_prone or arms_up");
}

World::World(uint64_t seed, Position initial, Organ target)
    : seed_(seed), patient_(Patient::generate(seed)), target_(target), rng_(seed ^ 0xA5A5F00DULL),
      position_(initial), initial_(initial), move_p_(patient_.traits().move_p),
      exam_rng_(seed ^ (0xC2B2AE3D27D4EB4FULL * (uint64_t(target) + 1))) {
  restless_ = exam_rng_.bernoulli(0.06);
  prone_refusal_ = exam_rng_.bernoulli(0.12);
  hidden_ = exam_rng_.bernoulli(0.01);
  if (restless_) move_p_ = 0.8;
  if (hidden_)  // over the spine: under the skin of the back, where every spine guideline scans
    patient_.add_obscuring_gas(target, organ_is_bone(target) ? Position::Prone : initial, /*fixed=*/true);
  // Bowel gas over the target, per examination (gas over the aorta says nothing about gas over the
  // bladder), for targets whose window crosses gas-filled bowel: the great vessels, the gallbladder
  // (duodenum, colon), the appendix, the stomach and the spleen (splenic flexure). Cleared by a change of
  // position. The patient's own draw (traits().gas_obscures_target) is kept for the stream but not used.
  const bool bowel_window = target == Organ::Aorta || target == Organ::Ivc || target == Organ::Gallbladder ||
                            target == Organ::Appendix || target == Organ::Stomach || target == Organ::Spleen;
  const bool gas = exam_rng_.bernoulli(0.07);
  if (!hidden_ && bowel_window && gas) patient_.add_obscuring_gas(target, initial);
  // An empty bladder (5 % of bladder examinations): the patient voided just before the scan (the
  // post-void-residual request of the guideline, or no one asked them to come with a full bladder). Nothing
  // brings it back within the examination, so the scan genuinely fails and the guideline's give-up is right.
  // Drawn after the draws above (for every target) so that no earlier event changes.
  empty_bladder_ = exam_rng_.bernoulli(0.05) && target == Organ::Bladder;
  if (empty_bladder_) patient_.empty_bladder();
  // A right kidney that is not in its fossa (1.5 % of right-kidney examinations): absent (1 %: a previous
  // nephrectomy, or agenesis) or a pelvic kidney (0.5 %). The rates are above the population's (agenesis and
  // a pelvic kidney are each of the order of one in a thousand; nephrectomy patients are more common in a
  // referred population), like the other rare events, so that the guideline's give-up path occurs. Neither
  // flank window nor the turn to the left shows the kidney, so the give-up is right. One draw, after every
  // draw above (for every target), so that no other examination changes.
  const double kidney_u = exam_rng_.uniform();
  if (target == Organ::KidneyRight && kidney_u < 0.015) {
    right_kidney_ = kidney_u < 0.01 ? KidneyPlace::Absent : KidneyPlace::Pelvic;
    patient_.displace_right_kidney(right_kidney_);
  }
  // Start at a random phase of the breathing cycle.
  time_ = rng_.uniform(0, patient_.traits().resp_period_s);
}

Rigid World::body_pose() const { return moved_ * patient_.body_to_world(position_); }

double World::resp_shift(double t) const {
  const PatientTraits& tr = patient_.traits();
  if (holding_breath(t)) return tr.resp_deep_m;
  return tr.resp_free_m * 0.5 * (1.0 - std::cos(2 * 3.14159265358979 * t / tr.resp_period_s));
}

PatientReply World::instruct(Instruction ins, double duration_s) {
  PatientReply r;
  switch (ins) {
    case Instruction::BreathHold: {
      const double p_fail = hold_requests_ == 0 ? patient_.traits().breath_hold_fail_p : 0.08;
      ++hold_requests_;
      time_ += 3.0;  // breathe in deeply
      if (rng_.bernoulli(p_fail)) {
        hold_ = false;
        r.complied = false;
        r.words = "The patient coughed and kept breathing instead of holding the breath.";
      } else {
        hold_ = true;
        hold_start_ = time_;
        hold_until_ = time_ + std::min(duration_s > 0 ? duration_s : 15.0, patient_.traits().hold_endurance_s);
        r.words = "The patient took a deep breath and is holding it.";
      }
      break;
    }
    case Instruction::BreatheNormally:
      hold_ = false;
      r.words = "The patient is breathing normally.";
      break;
    case Instruction::HoldStill:
      if (restless_) {  // pain or a tremor: the request barely helps
        move_p_ = std::max(0.6, move_p_ * 0.9);
        r.words = "The patient says they will try, but finds it hard to keep still.";
      } else {
        move_p_ *= 0.1;
        r.words = "The patient is lying still.";
      }
      break;
    case Instruction::ArmsUp:
      arms_up_ = true;
      time_ += 3.0;
      r.words = "The patient raised the arms above the head, widening the intercostal spaces.";
      break;
    case Instruction::TurnLeft:
    case Instruction::TurnRight:
    case Instruction::LieSupine:
    case Instruction::LieProne: {
      const Position to = ins == Instruction::TurnLeft    ? Position::LeftLateral
                          : ins == Instruction::TurnRight ? Position::RightLateral
                          : ins == Instruction::LieSupine ? Position::Supine
                                                          : Position::Prone;
      time_ += 10.0;
      if (to == Position::Prone && to != position_ && prone_refusal_ && prone_requests_++ == 0) {
        r.complied = false;  // turning face down is hard for some patients: the first request fails
        r.words = "The patient tries to turn over but is still lying " + std::string(position_name(position_)) +
                  " and asks for a moment.";
      } else if (to != position_) {
        position_ = to;
        moved_ = {};
        patient_.remove_obscuring_gas();  // the gas pocket moves away with the change of position
        r.words = std::string("The patient is now lying ") + (to == Position::Supine ? "on the back"
                                                             : to == Position::Prone ? "face down"
                                                             : to == Position::LeftLateral ? "on the left side"
                                                                                           : "on the right side") + ".";
      } else {
        r.words = std::string("The patient is already lying ") + position_name(to) + ".";
      }
      hold_ = false;
      break;
    }
  }
  r.breath_held = holding_breath(time_);
  r.position = position_;
  return r;
}

int World::draw_movement(int frames) {
  if (frames <= 0 || !rng_.bernoulli(move_p_)) return -1;
  return static_cast<int>(rng_.uniform(0.2, 0.8) * frames);
}

void World::apply_movement() {
  const double ang = rng_.uniform(0, 6.2831853);
  double mag = rng_.uniform(0.006, 0.014);
  if (restless_) mag *= 0.3;  // a restless patient fidgets (2–4 mm) rather than shifting on the bed
  Rigid m;
  m.t = Vec3(mag * std::cos(ang), mag * std::sin(ang), 0);
  m.R = axis_angle(Vec3::UnitZ(), rng_.normal(0, 0.02));
  // Rotate about the body's current centre, not the world origin.
  const Vec3 c = body_pose().t;
  Rigid about{m.R, c - m.R * c + m.t};
  moved_ = about * moved_;
}

}  // namespace russ::sim
