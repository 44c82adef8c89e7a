// Safety supervisor, randomised: 10,000 commands (moves and sweeps with random positions, tilts, normals,
// waypoint steps, speeds and forces, about half of them unsafe). An independent oracle re-derives every
// limit; the supervisor must agree on every command, and the arm behind it must receive only safe ones.
#include <gtest/gtest.h>

#include <cmath>

#include "agent/safety.h"
#include "sim/random.h"

using namespace russ::rt;

namespace {

class RecordingArm : public RobotArm {
 public:
  Pose pose() const override { return {}; }
  double measured_force_n() const override { return 0; }
  MotionResult move_to(const Pose& p, double v) override { moves.push_back({p, v}); return {}; }
  MotionResult follow(const Trajectory& t, double v, double f, const std::function<void(size_t)>&) override {
    sweeps.push_back({t, v, f});
    return {};
  }
  std::vector<std::pair<Pose, double>> moves;
  struct Sweep { Trajectory t; double v, f; };
  std::vector<Sweep> sweeps;
};

Mat3 rot(const Vec3& axis, double a) { return Eigen::AngleAxisd(a, axis.normalized()).toRotationMatrix(); }

// Probe pose pointing down with a tilt, at p.
Pose tilted(russ::sim::Rng& r, const Vec3& p, double max_tilt) {
  Pose q;
  q.p = p;
  Mat3 down;
  down << 0, -1, 0, -1, 0, 0, 0, 0, -1;
  const Vec3 axis(r.normal(), r.normal(), 0);
  q.R = rot(axis, r.uniform(0, max_tilt)) * down * rot(Vec3::UnitZ(), r.uniform(-3.14, 3.14));
  return q;
}

// The oracle: the limits restated from SafetyLimits, computed independently.
bool oracle_pose_ok(const Pose& p, const SafetyLimits& L) {
  for (int i = 0; i < 3; ++i)
    if (p.p[i] < L.workspace_min[i] || p.p[i] > L.workspace_max[i]) return false;
  const double c = -p.R(2, 2);  // cos(angle between probe axis and straight down)
  return std::acos(std::max(-1.0, std::min(1.0, c))) <= L.max_axis_tilt_rad;
}
bool oracle_follow_ok(const Trajectory& t, double v, double f, const SafetyLimits& L) {
  if (!(v > 0 && v <= L.max_contact_speed_mm_s) || !(f >= 0 && f <= L.max_force_n) || t.waypoints.empty()) return false;
  for (size_t i = 0; i < t.waypoints.size(); ++i) {
    const Waypoint& w = t.waypoints[i];
    if (!oracle_pose_ok(w.pose, L)) return false;
    if (std::acos(std::max(-1.0, std::min(1.0, -w.pose.R.col(2).dot(w.normal.normalized())))) > L.max_normal_tilt_rad) return false;
    if (i > 0) {
      const Waypoint& p = t.waypoints[i - 1];
      if ((w.pose.p - p.pose.p).norm() > L.max_step_m) return false;
      const Eigen::AngleAxisd d(p.pose.R.transpose() * w.pose.R);
      if (std::abs(d.angle()) > L.max_step_rad) return false;
    }
  }
  return true;
}

}  // namespace

TEST(Safety, RandomisedTenThousandCommandsNoUnsafePassesNoSafeRefused) {
  const SafetyLimits L;
  const SafetySupervisor sup(L);
  RecordingArm inner;
  SafeArm arm(inner, sup);
  russ::sim::Rng r(2024);
  int safe = 0, unsafe = 0, forwarded = 0;
  for (int n = 0; n < 10000; ++n) {
    const Vec3 centre(r.uniform(-0.9, 1.1), r.uniform(-0.75, 0.75), r.uniform(-0.1, 1.15));
    if (n % 3 == 0) {
      const Pose p = tilted(r, centre, r.uniform() < 0.8 ? 1.6 : 3.0);
      const double v = r.uniform() < 0.9 ? r.uniform(1, 100) : r.uniform(-10, 150);
      const bool ok = v > 0 && v <= L.max_free_speed_mm_s && oracle_pose_ok(p, L);
      const size_t before = inner.moves.size();
      const MotionResult m = arm.move_to(p, v);
      ASSERT_EQ(m.ok, ok) << "move " << n << ": " << m.message;
      ASSERT_EQ(inner.moves.size() - before, ok ? 1u : 0u);
      (ok ? safe : unsafe)++;
      forwarded += ok;
    } else {
      Trajectory t;
      const int k = 1 + int(r.uniform(0, 30));
      Pose p = tilted(r, centre, 0.5);
      const double step_scale = r.uniform() < 0.85 ? 0.008 : 0.02;
      for (int i = 0; i < k; ++i) {
        Waypoint w;
        w.pose = p;
        const double nt = r.uniform() < 0.95 ? r.uniform(0, 0.45) : r.uniform(0.45, 1.2);
        w.normal = -(rot(Vec3(r.normal(), r.normal(), r.normal()), nt) * p.R.col(2));
        t.waypoints.push_back(w);
        p.p += Vec3(r.normal(), r.normal(), 0.2 * r.normal()).normalized() * r.uniform(0, step_scale);
        p.R = p.R * rot(Vec3(r.normal(), r.normal(), r.normal()), r.uniform(0, r.uniform() < 0.95 ? 0.15 : 0.4));
      }
      const double v = r.uniform() < 0.9 ? r.uniform(1, 50) : r.uniform(-5, 120);
      const double f = r.uniform() < 0.9 ? r.uniform(0, 25) : r.uniform(-3, 40);
      const bool ok = oracle_follow_ok(t, v, f, L);
      const size_t before = inner.sweeps.size();
      const MotionResult m = arm.follow(t, v, f, nullptr);
      ASSERT_EQ(m.ok, ok) << "sweep " << n << ": " << m.message;
      ASSERT_EQ(inner.sweeps.size() - before, ok ? 1u : 0u);
      if (!ok) EXPECT_NE(m.message.find("refused"), std::string::npos);
      (ok ? safe : unsafe)++;
      forwarded += ok;
    }
  }
  // Both classes are well represented, and only safe commands reached the arm.
  EXPECT_GT(safe, 2500);
  EXPECT_GT(unsafe, 2500);
  EXPECT_EQ(forwarded, int(inner.moves.size() + inner.sweeps.size()));
  EXPECT_EQ(arm.refusals(), unsafe);
  for (const auto& s : inner.sweeps) EXPECT_TRUE(oracle_follow_ok(s.t, s.v, s.f, L));
}

TEST(Safety, RefusalSaysWhichLimit) {
  const SafetySupervisor sup;
  Trajectory t;
  Waypoint w;
  w.pose.R << 0, -1, 0, -1, 0, 0, 0, 0, -1;
  w.pose.p = Vec3(0.1, 0, 0.2);
  w.normal = Vec3(0, 0, 1);
  t.waypoints = {w};
  EXPECT_NE(sup.check_follow(t, 10, 28).reason.find("force 28.0 N"), std::string::npos);
  EXPECT_NE(sup.check_follow(t, 70, 8).reason.find("speed 70.0 mm/s"), std::string::npos);
  EXPECT_TRUE(sup.check_follow(t, 10, 8).ok);
}
