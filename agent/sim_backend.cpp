// The simulator as robot, camera, probe and patient (see sim_backend.h).
#include "agent/sim_backend.h"

#include <array>
#include <cmath>

#include "common/error.h"

namespace russ::rt {

namespace {
sim::Rigid to_rigid(const Pose& p) { return {p.R, p.p}; }
}  // namespace

SimBackend::SimBackend(uint64_t seed, const std::string& position, const std::string& organ, const std::string& side)
    : world_(seed, sim::position_from_name(position), sim::organ_from_catalog(organ, side)) {
  sim::Rng rng(seed ^ 0x5EEDCA11ULL);
  calib_error_.R = sim::axis_angle(sim::Vec3(rng.normal(), rng.normal(), rng.normal()), rng.normal(0, 0.006));
  calib_error_.t = sim::Vec3(rng.normal(0, 0.002), rng.normal(0, 0.002), rng.normal(0, 0.002));
  tcp_.p = Vec3(0.08, 0.45, 0.6);
  tcp_.R << 0, -1, 0, -1, 0, 0, 0, 0, -1;
}

MotionResult SimBackend::move_to(const Pose& target, double speed_mm_s) {
  const double d = (target.p - tcp_.p).norm();
  world_.advance(d / (speed_mm_s * 1e-3) + 0.5);
  tcp_ = target;
  force_ = 0;
  return {};
}

MotionResult SimBackend::follow(const Trajectory& traj, double speed_mm_s, double force_n,
                                const std::function<void(size_t)>& at_waypoint) {
  const MotionResult begun = begin_sweep(traj, speed_mm_s, force_n);
  if (!begun.ok) return begun;
  for (size_t i = 0; i < traj.waypoints.size(); ++i) {
    sweep_to(i);
    if (at_waypoint) at_waypoint(i);
  }
  return {};
}

MotionResult SimBackend::begin_sweep(const Trajectory& traj, double speed_mm_s, double force_n) {
  if (traj.waypoints.empty()) return {false, "the trajectory has no waypoints"};
  sweep_ = traj;
  sweep_speed_mm_s_ = speed_mm_s;
  sweep_force_n_ = force_n;
  sweep_move_at_ = world_.draw_movement(int(traj.waypoints.size()));
  sweep_next_ = 0;
  return {};
}

void SimBackend::sweep_to(size_t i) {
  if (i != sweep_next_ || i >= sweep_.waypoints.size())
    throw Error("sweep_to(" + std::to_string(i) + "): the next waypoint of the sweep is " + std::to_string(sweep_next_) + " of " +
                std::to_string(sweep_.waypoints.size()));
  if (i == 0) {  // approach the first waypoint and press to the commanded force
    world_.advance((sweep_.waypoints[0].pose.p - tcp_.p).norm() / 0.05 + 1.0);
  } else {
    world_.advance((sweep_.waypoints[i].pose.p - sweep_.waypoints[i - 1].pose.p).norm() / (sweep_speed_mm_s_ * 1e-3));
  }
  if (int(i) == sweep_move_at_) {
    world_.apply_movement();
    moved_flag_ = true;
  }
  tcp_ = sweep_.waypoints[i].pose;
  force_ = sweep_force_n_;
  ++sweep_next_;
}

PointCloud SimBackend::capture() {
  const sim::Rigid cam = to_rigid(tcp_) * calib_error_;
  const sim::DepthImage img = sim::capture_depth(world_, cam, sim::CameraSpec{}, world_.seed() * 31 + captures_++);
  PointCloud pc;
  pc.points.reserve(img.points.size());
  // The runtime maps camera points with the pose it believes (tcp_), not the true one.
  for (const sim::Vec3& p : img.points) pc.points.push_back(tcp_.R * p + tcp_.p);
  world_.advance(0.5);
  return pc;
}

UltrasoundFrame SimBackend::acquire() {
  const sim::SimFrame f = sim::render_frame(world_, to_rigid(tcp_), force_, spec_);
  UltrasoundFrame u;
  u.lines = spec_.lines;
  u.samples = spec_.samples;
  u.fov_rad = spec_.fov_rad;
  u.radius_m = spec_.radius_m;
  u.depth_m = spec_.depth_m;
  u.data = f.bmode;
  u.probe_pose = tcp_;
  u.time_s = world_.time();
  u.force_n = force_;
  u.id = next_frame_++;
  truth_[u.id] = sim::organ_section(f, world_.target());
  if (keep_labels_) labels_[u.id] = f.organ;
  return u;
}

const sim::OrganSection& SimBackend::truth(long id) const {
  auto it = truth_.find(id);
  if (it == truth_.end()) fail("no ground truth for ultrasound frame " + std::to_string(id));
  return it->second;
}

PatientAnswer SimBackend::say(const std::string& instruction, const std::string& message, double duration_s) {
  const sim::PatientReply r = world_.instruct(sim::instruction_from_name(instruction), duration_s);
  return {r.complied, r.breath_held, sim::position_name(r.position), r.words};
}

PatientStatus SimBackend::status() {
  PatientStatus s;
  s.breath_held = world_.holding_breath(world_.time());
  s.moved = moved_flag_;
  moved_flag_ = false;
  return s;
}

const Atlas& population_atlas() {
  static const Atlas atlas = [] {
    Atlas a;
    const int n = 64;
    std::map<std::string, std::array<double, 3>> acc;  // v, sin phi, cos phi
    for (int i = 0; i < n; ++i) {
      const sim::Patient P = sim::Patient::generate(900000000ULL + i);
      const sim::Torso& T = P.torso();
      for (const auto& [code, p] : P.landmarks()) {
        auto& s = acc[code];
        const double phi = std::atan2(p.x() / T.a, -p.z() / T.b);
        s[0] += (p.y() - T.y0) / (T.y1 - T.y0);
        s[1] += std::sin(phi);
        s[2] += std::cos(phi);
      }
    }
    for (const auto& [code, s] : acc) a.landmarks[code] = {s[0] / n, std::atan2(s[1], s[2])};
    // The same population's organs (catalog organs only, gas pockets of the obscured case excluded), y from the
    // torso's caudal end like the registered body frame.
    for (int i = 0; i < n; ++i) {
      const sim::Patient P = sim::Patient::generate(900000000ULL + i);
      const sim::Torso& T = P.torso();
      AtlasPatient ap;
      ap.a = T.a, ap.b = T.b, ap.length = T.y1 - T.y0;
      ap.resp_free_m = P.traits().resp_free_m, ap.resp_deep_m = P.traits().resp_deep_m;
      for (const sim::Shape& sh : P.shapes()) {
        if (sh.organ == sim::Organ::None || sh.tissue == sim::Tissue::Gas || sh.obscuring) continue;
        AtlasShape s;
        s.center = sh.e.center - Vec3(0, T.y0, 0);
        s.axes = sh.e.axes;
        s.radii = sh.e.radii;
        s.resp_gain = sh.resp_gain;
        ap.organs[sim::organ_name(sh.organ)].push_back(s);
      }
      a.patients.push_back(std::move(ap));
    }
    return a;
  }();
  return atlas;
}

}  // namespace russ::rt
