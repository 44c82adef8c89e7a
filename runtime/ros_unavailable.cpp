// The ROS backend in a build without ROS (RUSS_WITH_ROS off or its Debian packages missing): constructing a
// RosBackend or serving the simulated robot node is an Error that says how to get a build with ROS.
#include "common/error.h"
#include "runtime/ros_backend.h"

namespace russ::rt {

namespace {
[[noreturn]] void no_ros() {
  throw Error("this russ was built without ROS: install the ROS 1 packages (scripts/setup.sh does) and rebuild with -DRUSS_WITH_ROS=ON");
}
}  // namespace

bool ros_available() { return false; }

struct RosBackend::Impl {};

RosBackend::RosBackend(const RosOptions&) { no_ros(); }
RosBackend::~RosBackend() = default;
nlohmann::json RosBackend::robot_info() const { no_ros(); }
void RosBackend::arm() { no_ros(); }
bool RosBackend::armed() const { return false; }
void RosBackend::emergency_stop(const std::string&) {}
bool RosBackend::stopped() const { return true; }
std::string RosBackend::stop_reason() const { return "no ROS in this build"; }
bool RosBackend::lost() const { return true; }
long RosBackend::motion_commands_sent() const { return 0; }
void RosBackend::publish_event(const nlohmann::json&) {}
void RosBackend::publish_markers(const Trajectory&) {}
Pose RosBackend::pose() const { no_ros(); }
double RosBackend::measured_force_n() const { no_ros(); }
MotionResult RosBackend::move_to(const Pose&, double) { no_ros(); }
MotionResult RosBackend::follow(const Trajectory&, double, double, const std::function<void(size_t)>&) { no_ros(); }
PointCloud RosBackend::capture() { no_ros(); }
Pose RosBackend::camera_pose() const { no_ros(); }
UltrasoundFrame RosBackend::acquire() { no_ros(); }
PatientAnswer RosBackend::say(const std::string&, const std::string&, double) { no_ros(); }
PatientStatus RosBackend::status() { no_ros(); }

int run_sim_robot_node(const SimRobotNodeOptions&) { no_ros(); }

}  // namespace russ::rt
