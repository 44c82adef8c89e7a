// SimBackend — the simulator behind the robot interfaces: one sim::World (patient, clock, respiration)
// driven as arm, RGB-D camera, ultrasound probe and patient channel. It also keeps, per acquired frame, the
// ground-truth visibility of the target organ — for the success check only; no tool may read it.
#pragma once

#include <map>
#include <memory>

#include "agent/interfaces.h"
#include "agent/planner.h"
#include "sim/rgbd.h"
#include "sim/ultrasound.h"
#include "sim/world.h"

namespace russ::rt {

class SimBackend : public RobotArm, public DepthCamera, public UltrasoundProbe, public PatientChannel {
 public:
  SimBackend(uint64_t seed, const std::string& patient_position, const std::string& organ, const std::string& side);

  // RobotArm
  Pose pose() const override { return tcp_; }
  double measured_force_n() const override { return force_; }
  MotionResult move_to(const Pose& target, double speed_mm_s) override;
  MotionResult follow(const Trajectory& traj, double speed_mm_s, double force_n,
                      const std::function<void(size_t)>& at_waypoint) override;
  // follow() one waypoint at a time, for a robot driven waypoint by waypoint (the ROS robot node): begin_sweep
  // draws the sweep's patient movement, sweep_to(i) moves to waypoint i (0, 1, … in order; the approach and
  // press at 0). follow() is exactly begin_sweep + sweep_to(i), at_waypoint(i) for each i.
  MotionResult begin_sweep(const Trajectory& traj, double speed_mm_s, double force_n);
  void sweep_to(size_t i);
  size_t sweep_waypoints_done() const { return sweep_next_; }
  // DepthCamera (mounted so that its optical axis is the TCP z axis, small hand–eye calibration error)
  PointCloud capture() override;
  Pose camera_pose() const override { return tcp_; }
  // UltrasoundProbe
  UltrasoundFrame acquire() override;
  // PatientChannel
  PatientAnswer say(const std::string& instruction, const std::string& message, double duration_s) override;
  PatientStatus status() override;

  Devices devices() { return {this, this, this, this}; }
  const sim::World& world() const { return world_; }
  sim::Organ target() const { return world_.target(); }
  // Ground truth of the target organ in a frame this backend produced.
  const sim::OrganSection& truth(long frame_id) const;
  // Diagnostics only (never the tools): keep every frame's ground-truth organ label per sample.
  void keep_labels(bool on) { keep_labels_ = on; }
  const std::vector<uint8_t>* labels(long frame_id) const {
    auto it = labels_.find(frame_id);
    return it == labels_.end() ? nullptr : &it->second;
  }
  const sim::ProbeSpec& probe_spec() const { return spec_; }
  long frames_rendered() const { return next_frame_; }

 private:
  sim::World world_;
  sim::ProbeSpec spec_;
  sim::Rigid calib_error_;
  Pose tcp_;
  double force_ = 0;
  long next_frame_ = 0;
  int captures_ = 0;
  bool moved_flag_ = false;
  Trajectory sweep_;                  // the sweep begun by begin_sweep
  double sweep_speed_mm_s_ = 0, sweep_force_n_ = 0;
  int sweep_move_at_ = -1;
  size_t sweep_next_ = 0;
  std::map<long, sim::OrganSection> truth_;
  bool keep_labels_ = false;
  std::map<long, std::vector<uint8_t>> labels_;
};

// Population atlas of the simulator's patient generator (mean landmark placement over `n` patients drawn
// from seeds no examination uses) — the simulator's stand-in for a skeleton model learned from people.
const Atlas& population_atlas();

}  // namespace russ::rt
