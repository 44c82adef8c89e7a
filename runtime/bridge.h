// Bridge backend — the robot interfaces of interfaces.h spoken over a JSON-lines TCP protocol
// (russ-bridge-v1, docs/bridge.md), so that a lab's ROS node or robot controller can sit on the other side.
// russ is the client; the robot node listens. Every request carries an id and gets one reply; a sweep
// (`follow`) streams one `waypoint` event per reached waypoint which russ acknowledges with `continue`
// (frames are acquired in between), and `stop` (no id, no reply) halts motion at once. Motion needs an
// explicit `arm`; after a stop the robot is disarmed. A lost connection (EOF, socket error or a reply
// timeout) makes every later call throw DeviceLost, which ends the episode as Stopped.
#pragma once

#include <atomic>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "agent/interfaces.h"

namespace russ::rt {

inline constexpr const char* kBridgeProtocol = "russ-bridge-v1";
// The longest message line russ reads from the robot (a depth cloud in base64 is the largest, ~10 MB); longer
// lines, JSON nested deeper than kMaxJsonDepth or numbers beyond a double count as a lost connection.
inline constexpr size_t kMaxBridgeLineBytes = size_t(256) << 20;

// Wire encodings shared by both ends (docs/bridge.md).
nlohmann::json pose_to_json(const Pose& p);              // {"p": [x, y, z], "R": [[..], [..], [..]]} (rows)
Pose pose_from_json(const nlohmann::json& j);            // throws russ::Error naming the field
nlohmann::json trajectory_to_json(const Trajectory& t);  // [{"pose", "surface_point", "normal"}, ...]
Trajectory trajectory_from_json(const nlohmann::json& j);
nlohmann::json frame_to_json(const UltrasoundFrame& f);  // data: base64 of little-endian float32
UltrasoundFrame frame_from_json(const nlohmann::json& j);
nlohmann::json cloud_to_json(const PointCloud& c);       // points: base64 of little-endian float64 xyz
PointCloud cloud_from_json(const nlohmann::json& j);
std::string base64_encode(const std::string& bytes);
std::string base64_decode(const std::string& text);      // throws on a bad character

// One JSON object per line over a connected TCP socket. Writes are serialised (an emergency stop may be
// sent from another thread while the main thread waits for a reply); reads are for one thread.
class LineSocket {
 public:
  LineSocket() = default;
  explicit LineSocket(int fd) : fd_(fd) {}
  ~LineSocket();
  LineSocket(const LineSocket&) = delete;
  LineSocket& operator=(const LineSocket&) = delete;

  static int connect_tcp(const std::string& host, int port, double timeout_s);  // throws DeviceLost
  // Listening socket on host:port (port 0 = any free port); returns the fd and sets `port`.
  static int listen_tcp(const std::string& host, int& port);

  void reset(int fd);
  bool open() const { return fd_ >= 0; }
  int fd() const { return fd_; }
  // False when the connection is gone.
  bool send(const nlohmann::json& msg);
  // Next message; false on EOF, error, bad JSON line (json_try_parse), a line over kMaxBridgeLineBytes, or after
  // `timeout_s` (< 0 = wait forever).
  bool receive(nlohmann::json& msg, double timeout_s);
  void close();

 private:
  std::atomic<int> fd_{-1};
  std::mutex write_mu_;
  std::string buf_;
};

struct BridgeOptions {
  std::string host = "127.0.0.1";
  int port = 7070;
  double connect_timeout_s = 5;
  double reply_timeout_s = 10;   // longest wait for any one message from the robot
};

class BridgeBackend : public RobotArm, public DepthCamera, public UltrasoundProbe, public PatientChannel {
 public:
  // Connects and exchanges `hello` (protocol version); throws DeviceLost when the robot cannot be reached.
  explicit BridgeBackend(const BridgeOptions& opt);
  ~BridgeBackend() override;

  const nlohmann::json& robot_info() const { return hello_; }
  // Asks the robot to enable motion. Until then every move/follow is refused here and never sent.
  void arm();
  bool armed() const { return armed_; }
  // Thread-safe: sends `stop`, disarms, and refuses motion from now on. Safe to call from any thread.
  void emergency_stop(const std::string& reason);
  bool stopped() const { return stopped_; }
  std::string stop_reason() const;
  bool lost() const { return lost_; }
  // Closes the connection (the robot must stop); later calls throw DeviceLost.
  void disconnect();
  // Messages sent/received so far, for tests and the audit log.
  long motion_commands_sent() const { return motion_sent_; }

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

 private:
  nlohmann::json request(const std::string& op, nlohmann::json payload) const;  // throws DeviceLost
  nlohmann::json wait_reply(long id) const;
  [[noreturn]] void lose(const std::string& why) const;
  std::optional<MotionResult> motion_gate() const;

  BridgeOptions opt_;
  mutable LineSocket sock_;
  mutable long next_id_ = 1;
  mutable std::atomic<bool> lost_{false};
  mutable std::string lost_reason_;
  std::atomic<bool> armed_{false}, stopped_{false};
  mutable std::mutex stop_mu_;
  std::string stop_reason_;
  nlohmann::json hello_;
  std::atomic<long> motion_sent_{0};
};

}  // namespace russ::rt
