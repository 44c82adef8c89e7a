// Safety checks of arm commands (see safety.h).
#include "agent/safety.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace russ::rt {

namespace {
std::string fmt(const char* f, double a, double b) {
  char buf[160];
  std::snprintf(buf, sizeof buf, f, a, b);
  return buf;
}
double deg(double r) { return r * 180.0 / 3.14159265358979; }
double angle_between(const Vec3& a, const Vec3& b) {
  return std::acos(std::clamp(a.normalized().dot(b.normalized()), -1.0, 1.0));
}
double rotation_angle(const Mat3& A, const Mat3& B) {
  const double c = 0.5 * ((A.transpose() * B).trace() - 1.0);
  return std::acos(std::clamp(c, -1.0, 1.0));
}
bool finite(const Pose& p) { return p.p.allFinite() && p.R.allFinite(); }
}  // namespace

SafetyVerdict SafetySupervisor::check_pose(const Pose& p, const std::string& what) const {
  if (!finite(p)) return {false, what + " is not a finite pose"};
  if ((p.R.transpose() * p.R - Mat3::Identity()).cwiseAbs().maxCoeff() > 1e-6 || p.R.determinant() < 0)
    return {false, what + " has an invalid orientation (not a rotation)"};
  for (int i = 0; i < 3; ++i)
    if (p.p[i] < limits_.workspace_min[i] || p.p[i] > limits_.workspace_max[i])
      return {false, what + " lies outside the workspace (" + std::string("xyz").substr(i, 1) + " = " +
                         fmt("%.3f m, allowed [%.2f", p.p[i], limits_.workspace_min[i]) +
                         fmt(", %.2f] m)", limits_.workspace_max[i], 0)};
  const double tilt = angle_between(p.R.col(2), Vec3(0, 0, -1));
  if (tilt > limits_.max_axis_tilt_rad)
    return {false, what + fmt(" points the probe %.0f° away from straight down (limit %.0f°)", deg(tilt),
                              deg(limits_.max_axis_tilt_rad))};
  return {};
}

SafetyVerdict SafetySupervisor::check_move(const Pose& target, double speed) const {
  if (!(speed > 0) || speed > limits_.max_free_speed_mm_s)
    return {false, fmt("speed %.1f mm/s is outside (0, %.0f] mm/s for free-space moves", speed, limits_.max_free_speed_mm_s)};
  return check_pose(target, "the target pose");
}

SafetyVerdict SafetySupervisor::check_follow(const Trajectory& traj, double speed, double force) const {
  if (traj.waypoints.empty()) return {false, "the trajectory has no waypoints"};
  if (!(speed > 0) || speed > limits_.max_contact_speed_mm_s)
    return {false, fmt("speed %.1f mm/s is outside (0, %.0f] mm/s for motion in contact", speed,
                       limits_.max_contact_speed_mm_s)};
  if (!(force >= 0) || force > limits_.max_force_n)
    return {false, fmt("contact force %.1f N is outside [0, %.0f] N", force, limits_.max_force_n)};
  for (size_t i = 0; i < traj.waypoints.size(); ++i) {
    const Waypoint& w = traj.waypoints[i];
    const std::string name = "waypoint " + std::to_string(i);
    if (SafetyVerdict v = check_pose(w.pose, name); !v.ok) return v;
    if (!w.normal.allFinite() || w.normal.norm() < 0.5) return {false, name + " has no valid skin normal"};
    const double nt = angle_between(w.pose.R.col(2), -w.normal);
    if (nt > limits_.max_normal_tilt_rad)
      return {false, name + fmt(" tilts the probe %.0f° from the skin normal (limit %.0f°)", deg(nt),
                                deg(limits_.max_normal_tilt_rad))};
    if (i > 0) {
      const Waypoint& p = traj.waypoints[i - 1];
      const double step = (w.pose.p - p.pose.p).norm();
      if (step > limits_.max_step_m)
        return {false, name + fmt(" jumps %.1f mm from the previous one (limit %.0f mm)", step * 1e3, limits_.max_step_m * 1e3)};
      const double rot = rotation_angle(p.pose.R, w.pose.R);
      if (rot > limits_.max_step_rad)
        return {false, name + fmt(" turns %.1f° from the previous one (limit %.0f°)", deg(rot), deg(limits_.max_step_rad))};
    }
  }
  return {};
}

MotionResult SafeArm::move_to(const Pose& target, double speed) {
  const SafetyVerdict v = sup_.check_move(target, speed);
  if (!v.ok) {
    ++refusals_;
    return {false, "Safety supervisor refused the move: " + v.reason + "."};
  }
  return inner_.move_to(target, speed);
}

MotionResult SafeArm::follow(const Trajectory& traj, double speed, double force, const std::function<void(size_t)>& cb) {
  const SafetyVerdict v = sup_.check_follow(traj, speed, force);
  if (!v.ok) {
    ++refusals_;
    return {false, "Safety supervisor refused the sweep: " + v.reason + "."};
  }
  return inner_.follow(traj, speed, force, cb);
}

}  // namespace russ::rt
