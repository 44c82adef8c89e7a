// SafetySupervisor — every arm command passes here before it reaches a backend: workspace box, speed
// (free space / in contact), contact force, probe tilt (against the downward vertical and against the skin
// normal of each contact waypoint) and jumps between consecutive waypoints. An unsafe command is refused
// with a sentence saying which limit and by how much, and never reaches the arm. Limits after
// shared/research/us_sim_anchors.md §4.3–4.4 (force hard stop 25 N, contact speed ≤ 50 mm/s).
#pragma once

#include <string>

#include "agent/interfaces.h"

namespace russ::rt {

struct SafetyLimits {
  Vec3 workspace_min = Vec3(-0.75, -0.6, 0.0);
  Vec3 workspace_max = Vec3(0.95, 0.6, 1.0);
  double max_free_speed_mm_s = 100;
  double max_contact_speed_mm_s = 50;
  double max_force_n = 25;
  double max_axis_tilt_rad = 100.0 * 3.14159265358979 / 180.0;   // probe axis vs straight down
  double max_normal_tilt_rad = 30.0 * 3.14159265358979 / 180.0;  // probe axis vs into-skin normal
  double max_step_m = 0.012;                                     // between consecutive waypoints
  double max_step_rad = 10.0 * 3.14159265358979 / 180.0;
};

struct SafetyVerdict {
  bool ok = true;
  std::string reason;  // "" when ok
};

class SafetySupervisor {
 public:
  explicit SafetySupervisor(SafetyLimits limits = {}) : limits_(limits) {}
  SafetyVerdict check_move(const Pose& target, double speed_mm_s) const;
  SafetyVerdict check_follow(const Trajectory& traj, double speed_mm_s, double force_n) const;
  const SafetyLimits& limits() const { return limits_; }

 private:
  SafetyVerdict check_pose(const Pose& p, const std::string& what) const;
  SafetyLimits limits_;
};

// The arm as the tools see it: checks every command with the supervisor and forwards only safe ones.
class SafeArm : public RobotArm {
 public:
  SafeArm(RobotArm& inner, const SafetySupervisor& sup) : inner_(inner), sup_(sup) {}
  Pose pose() const override { return inner_.pose(); }
  double measured_force_n() const override { return inner_.measured_force_n(); }
  MotionResult move_to(const Pose& target, double speed_mm_s) override;
  MotionResult follow(const Trajectory& traj, double speed_mm_s, double force_n,
                      const std::function<void(size_t)>& at_waypoint) override;
  int refusals() const { return refusals_; }

 private:
  RobotArm& inner_;
  const SafetySupervisor& sup_;
  int refusals_ = 0;
};

}  // namespace russ::rt
