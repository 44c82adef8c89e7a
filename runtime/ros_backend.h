// RosBackend — the four robot interfaces (agent/interfaces.h) over ROS 1 topics with standard messages
// (docs/ros.md is the contract a lab's robot must meet; defaults follow iiwa_stack's names). This header is
// ROS-free: the roscpp side is behind a pimpl in ros_backend.cpp, built only with RUSS_WITH_ROS; without it
// constructing a RosBackend throws an Error saying so.
//
// How a call crosses: every motion is a pose command (geometry_msgs/PoseStamped) whose header.stamp is
// unique; the contact force (WrenchStamped) and the speed limit (TwistStamped) for it carry the same stamp,
// so the robot can pair them whatever order the three topics deliver in. The robot answers with
// std_msgs/Time on DestinationReached holding that stamp. A sweep is announced whole (nav_msgs/Path) and
// then commanded waypoint by waypoint: russ acquires the ultrasound frame at each one before sending the
// next. Frames and point clouds are requested by a std_msgs/Header trigger and answered with that stamp
// (or, `trigger_frames: false`, the first one to arrive after the probe did).
//
// Safety: the supervisor's checks run before any of this (the ToolBox wraps this arm); here, nothing is
// published unless armed, the measured pose and wrench must be fresher than `stale_s` (default 0.2 s) before
// every command and while waiting for one (else the motion halts: nothing more is sent, and the call fails once
// the state is fresh again), an e-stop on the e-stop topic (from the lab, or russ's own) halts at once and for
// good, and a robot whose state stays away for `lost_s`, whose publishers vanish or which does not answer within
// `reply_timeout_s` is lost: DeviceLost, the episode ends as stopped, nothing more is published.
#pragma once

#include <atomic>
#include <functional>
#include <memory>
#include <string>

#include <nlohmann/json.hpp>

#include "agent/interfaces.h"

namespace russ {
class ConfigReader;
}

namespace russ::rt {

struct RosTopics {
  // robot → russ
  std::string state_pose = "/iiwa/state/CartesianPose";                 // geometry_msgs/PoseStamped (TCP in base)
  std::string state_wrench = "/iiwa/state/CartesianWrench";             // geometry_msgs/WrenchStamped (force.z: along the probe axis)
  std::string destination_reached = "/iiwa/state/DestinationReached";   // std_msgs/Time (the command's stamp)
  std::string ultrasound_image = "/ultrasound/image";                   // sensor_msgs/Image, 32FC1, one row per scan line
  std::string points = "/camera/depth/points";                          // sensor_msgs/PointCloud2 (x, y, z), base frame
  std::string patient_answer = "/russ/patient/answer";                  // std_msgs/String, JSON
  std::string patient_status = "/russ/patient/status";                  // std_msgs/String, JSON
  std::string armed_state = "/russ/robot/armed";                        // std_msgs/Bool, latched (motion enabled)
  // russ → robot
  std::string command_pose = "/iiwa/command/CartesianPose";             // geometry_msgs/PoseStamped
  std::string command_wrench = "/iiwa/command/CartesianWrench";         // geometry_msgs/WrenchStamped (0: free space)
  std::string command_speed = "/iiwa/command/CartesianVelocityLimit";   // geometry_msgs/TwistStamped (linear.x m/s)
  std::string sweep = "/russ/sweep";                                    // nav_msgs/Path (the whole sweep, before its first waypoint)
  std::string ultrasound_trigger = "/ultrasound/trigger";               // std_msgs/Header
  std::string points_trigger = "/camera/depth/trigger";                 // std_msgs/Header
  std::string say = "/russ/patient/say";                                // std_msgs/String, JSON
  std::string patient_status_request = "/russ/patient/status_request";  // std_msgs/Header
  std::string arm = "/russ/arm";                                        // std_msgs/Bool, latched
  // both ways
  std::string estop = "/russ/estop";                                    // std_msgs/Bool (true: halt now)
  // russ → visualisation and records
  std::string markers = "/russ/markers";                                // visualization_msgs/MarkerArray, latched
  std::string agent_steps = "/russ/agent/steps";                        // std_msgs/String, JSON per agent step
  std::string audit = "/russ/audit";                                    // std_msgs/String, JSON per audit event
};

struct RosOptions {
  std::string master_uri;          // "" = $ROS_MASTER_URI
  std::string node_name = "russ";
  std::string base_frame = "iiwa_link_0";
  std::string tool_frame = "iiwa_link_ee";
  std::string ultrasound_params = "/ultrasound";  // <ns>/fov_rad, <ns>/radius_m, <ns>/depth_m on the parameter server
  RosTopics topics;
  Pose camera_in_tool;             // hand–eye calibration: camera pose in the TCP frame (default identity)
  bool trigger_frames = true;      // request each frame / cloud (false: take the next one streamed)
  double stale_s = 0.2;            // measured pose and wrench older than this: motion halted
  double lost_s = 2.0;             // no state at all for this long: the robot is lost
  double connect_timeout_s = 10;   // master, robot state and subscriptions
  double reply_timeout_s = 10;     // longest wait for one answer (destination, frame, cloud, patient)
  std::string bag_path;            // "" = no bag
};

// Reads a "ros" config object (configs/ros.json): every key optional, unknown keys rejected.
void read_config(ConfigReader& r, RosOptions& o);
RosOptions load_ros_options(const std::string& path);
nlohmann::json ros_options_to_json(const RosOptions& o);

// Whether this build has the ROS backend (RUSS_WITH_ROS).
bool ros_available();

class RosBackend : public RobotArm, public DepthCamera, public UltrasoundProbe, public PatientChannel {
 public:
  // Connects to the master, subscribes and waits for the robot's state; throws DeviceLost when the master or
  // the robot cannot be reached within connect_timeout_s, Error when this build has no ROS.
  explicit RosBackend(const RosOptions& opt);
  ~RosBackend() override;  // disarms, closes the bag

  nlohmann::json robot_info() const;
  void arm();
  bool armed() const;
  // Thread-safe: publishes the e-stop, disarms, refuses motion from now on.
  void emergency_stop(const std::string& reason);
  bool stopped() const;
  std::string stop_reason() const;
  bool lost() const;
  long motion_commands_sent() const;
  // Records (bag) and publishes an agent step or an audit event as JSON on agent_steps / audit.
  void publish_event(const nlohmann::json& event);
  // The planned sweep and its surface points as a MarkerArray (RViz); also called by follow().
  void publish_markers(const Trajectory& traj);

  // RobotArm
  Pose pose() const override;
  double measured_force_n() const override;
  MotionResult move_to(const Pose& target, double speed_mm_s) override;
  MotionResult follow(const Trajectory& traj, double speed_mm_s, double force_n,
                      const std::function<void(size_t)>& at_waypoint) override;
  // DepthCamera
  PointCloud capture() override;
  Pose camera_pose() const override;
  // UltrasoundProbe
  UltrasoundFrame acquire() override;
  // PatientChannel
  PatientAnswer say(const std::string& instruction, const std::string& message, double duration_s) override;
  PatientStatus status() override;

  Devices devices() { return {this, this, this, this}; }

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

// The simulated robot behind the same topics (`russ sim robot-node`): SimBackend for one guideline's patient
// setup and seed, state published at `rate_hz`, motion only when armed, halted by the e-stop. Faults for tests
// and for labs rehearsing their own failure handling: after `stale_after_waypoints` sweep waypoints the state
// stops for `stale_for_s` (for good when negative; the node stays up); after `exit_after_waypoints` the node
// exits at once (exit code 3).
struct SimRobotNodeOptions {
  std::string master_uri;          // "" = $ROS_MASTER_URI
  std::string node_name = "russ_sim_robot";
  uint64_t seed = 1;
  std::string position = "supine", organ = "kidney", side = "right";
  RosTopics topics;
  std::string base_frame = "iiwa_link_0";
  std::string ultrasound_params = "/ultrasound";
  double rate_hz = 100;
  long stale_after_waypoints = -1;
  double stale_for_s = -1;         // how long the stale fault lasts (-1: for good)
  long exit_after_waypoints = -1;
  std::string log_path;            // JSON lines of every executed motion and fault ("" = none)
};

// Serves until SIGINT / SIGTERM (or the master goes away); returns the process exit code.
int run_sim_robot_node(const SimRobotNodeOptions& opt);

}  // namespace russ::rt
