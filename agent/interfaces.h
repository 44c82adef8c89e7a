// Robot-side interfaces the tools program against — implemented by the simulator backend now and by a
// real-robot bridge later. Plain data in the robot base frame (metres, radians, newtons); no simulator
// types cross this line, and nothing here knows about ground truth.
//
//   tools ──► SafetySupervisor ──► RobotArm      (move to pose, follow trajectory under force)
//         └──────────────────────► DepthCamera   (point cloud in the base frame)
//         └──────────────────────► UltrasoundProbe (frames with the probe pose)
//         └──────────────────────► PatientChannel  (spoken instructions and the answer)
#pragma once

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Dense>

#include "common/error.h"

namespace russ::rt {

using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;

// Probe (TCP) pose: columns of R = x array direction (image lateral), y elevation, z probe axis into the
// body; p = centre of the probe face. Camera poses use x right, y down, z optical axis.
struct Pose {
  Vec3 p = Vec3::Zero();
  Mat3 R = Mat3::Identity();
};

struct Waypoint {
  Pose pose;
  Vec3 surface_point = Vec3::Zero();  // where the face touches the skin
  Vec3 normal = Vec3::UnitZ();        // outward skin normal there
};

struct Trajectory {
  std::vector<Waypoint> waypoints;    // consecutive waypoints ≤ a few mm apart
  double length_m() const;
};

// One ultrasound frame on the pre-scan grid (line-major, display values in [0, 1]).
struct UltrasoundFrame {
  int lines = 0, samples = 0;
  double fov_rad = 0, radius_m = 0, depth_m = 0;
  std::vector<float> data;
  Pose probe_pose;                    // where the robot says the probe was
  double time_s = 0;
  double force_n = 0;
  long id = -1;                       // backend frame id (for logs and image files)

  float at(int line, int sample) const { return data[size_t(line) * samples + sample]; }
  double line_angle(int i) const { return (double(i) / (lines - 1) - 0.5) * fov_rad; }
  double sample_depth(int k) const { return (k + 0.5) * depth_m / samples; }
  // Base-frame position of a pre-scan sample.
  Vec3 position(int line, double sample) const;
};

struct PointCloud {
  std::vector<Vec3> points;           // base frame
};

// A device that can no longer be reached (a lost bridge connection): the agent loop ends the episode as
// Stopped instead of running further tools. Backends that cannot fail this way never throw it.
class DeviceLost : public Error {
 public:
  explicit DeviceLost(const std::string& what) : Error(what) {}
};

// A command the arm refuses or cannot complete; the tools turn it into an observation.
struct MotionResult {
  bool ok = true;
  std::string message;
};

class RobotArm {
 public:
  virtual ~RobotArm() = default;
  virtual Pose pose() const = 0;
  virtual double measured_force_n() const = 0;
  // Free-space move (position control).
  virtual MotionResult move_to(const Pose& target, double speed_mm_s) = 0;
  // Follows the waypoints in contact (impedance control) at `speed_mm_s` with `force_n` along the probe
  // axis; calls `at_waypoint(i)` when waypoint i is reached (the caller grabs an ultrasound frame there).
  virtual MotionResult follow(const Trajectory& traj, double speed_mm_s, double force_n,
                              const std::function<void(size_t)>& at_waypoint) = 0;
};

class DepthCamera {
 public:
  virtual ~DepthCamera() = default;
  // Captures one view from the camera's current pose (mounted on the arm), in the base frame.
  virtual PointCloud capture() = 0;
  // Pose of the camera in the base frame for a given flange/TCP pose (hand–eye calibration).
  virtual Pose camera_pose() const = 0;
};

class UltrasoundProbe {
 public:
  virtual ~UltrasoundProbe() = default;
  virtual UltrasoundFrame acquire() = 0;
};

struct PatientAnswer {
  bool complied = true;
  bool breath_held = false;
  std::string position;               // supine | prone | left_lateral | right_lateral
  std::string words;
};

// What the room's monitoring (respiration belt, camera motion detection) reports about the patient.
struct PatientStatus {
  bool breath_held = false;           // holding the breath now
  bool moved = false;                 // moved since the previous status query
};

class PatientChannel {
 public:
  virtual ~PatientChannel() = default;
  virtual PatientAnswer say(const std::string& instruction, const std::string& message, double duration_s) = 0;
  virtual PatientStatus status() = 0;
};

// The four devices of one examination, as the tools see them.
struct Devices {
  RobotArm* arm = nullptr;
  DepthCamera* camera = nullptr;
  UltrasoundProbe* probe = nullptr;
  PatientChannel* patient = nullptr;
};

}  // namespace russ::rt
