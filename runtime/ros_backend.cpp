// The ROS 1 backend (see ros_backend.h and docs/ros.md): publishers and subscribers on a private callback
// queue served by one spinner thread; every call waits on a condition variable for its answer while it
// watches the robot's state (stale: the motion halts; gone: DeviceLost) and the e-stop.
#include "runtime/ros_backend.h"

#include <chrono>
#include <condition_variable>
#include <map>
#include <mutex>

#include <geometry_msgs/TwistStamped.h>
#include <geometry_msgs/WrenchStamped.h>
#include <ros/callback_queue.h>
#include <std_msgs/Bool.h>
#include <std_msgs/Header.h>
#include <std_msgs/String.h>
#include <std_msgs/Time.h>
#include <visualization_msgs/MarkerArray.h>

#include "common/error.h"
#include "common/json_util.h"
#include "common/text.h"
#include "runtime/ros_msgs.h"

namespace russ::rt {

using nlohmann::json;
using Clock = std::chrono::steady_clock;
namespace rm = ros_msgs;

bool ros_available() { return true; }

struct RosBackend::Impl {
  RosOptions opt;
  ros::CallbackQueue queue;
  std::unique_ptr<ros::NodeHandle> nh;
  std::unique_ptr<ros::AsyncSpinner> spinner;
  ros::Publisher pub_pose, pub_wrench, pub_speed, pub_sweep, pub_us_trigger, pub_pc_trigger, pub_say, pub_status_request, pub_arm,
      pub_estop, pub_markers, pub_steps, pub_audit;
  std::vector<ros::Subscriber> subs;
  ros::Subscriber sub_pose, sub_wrench;
  std::unique_ptr<BagWriter> bag;

  mutable std::mutex mu;
  std::condition_variable cv;
  // What the robot said, guarded by mu.
  Pose pose;
  double force_n = 0;
  bool have_pose = false, have_wrench = false, robot_armed = false, had_publishers = false;
  Clock::time_point pose_at, wrench_at;
  std::map<uint64_t, bool> reached;                        // stamps the robot reported reached
  std::map<uint64_t, sensor_msgs::ImageConstPtr> images;   // by stamp
  sensor_msgs::ImageConstPtr last_image;
  Clock::time_point last_image_at;
  std::map<uint64_t, sensor_msgs::PointCloud2ConstPtr> clouds;
  sensor_msgs::PointCloud2ConstPtr last_cloud;
  Clock::time_point last_cloud_at;
  std::map<long, json> answers, statuses;
  bool armed = false, stopped = false, lost = false;
  std::string stop_reason, lost_reason;
  long motion_sent = 0, next_request = 1, next_frame = 0;
  ros::Time last_stamp;
  double fov = 0, radius = 0, depth = 0;
  visualization_msgs::MarkerArray markers;                 // what /russ/markers shows now

  // A fresh, strictly increasing stamp (the key that pairs a command with its answer).
  ros::Time stamp() {
    ros::Time t = ros::Time::now();
    if (t <= last_stamp) t = last_stamp + ros::Duration(0, 1000);
    last_stamp = t;
    return t;
  }

  template <class M>
  void send(ros::Publisher& p, const std::string& topic, const M& m, bool latching = false) {
    p.publish(m);
    rm::record(bag.get(), topic, m, ros::Time::now(), latching);
  }

  [[noreturn]] void lose(std::unique_lock<std::mutex>& lk, const std::string& why) {
    if (!lost) {
      lost = true;
      lost_reason = why;
      armed = false;
    }
    lk.unlock();
    cv.notify_all();
    throw DeviceLost("ROS robot lost: " + why);
  }

  // The state check every motion makes (mu held): "" when the robot may be commanded, else why not. Throws
  // DeviceLost when the robot is gone. Stale state: nothing more is sent, and the call waits (sending nothing)
  // until the state is fresh again — then the motion fails as halted — or stays away for lost_s: lost.
  std::string motion_problem(std::unique_lock<std::mutex>& lk) {
    std::string p = state_problem(lk);
    if (p.rfind("robot state stale", 0) != 0) return p;
    while (state_problem(lk).rfind("robot state stale", 0) == 0) cv.wait_for(lk, std::chrono::milliseconds(10));
    return p;
  }

  std::string state_problem(std::unique_lock<std::mutex>& lk) {
    if (lost) throw DeviceLost("ROS robot lost: " + lost_reason);
    if (stopped) return "emergency stop (" + stop_reason + "): motion halted";
    if (!armed) return "not armed: motion is refused until the operator arms the robot";
    if (!robot_armed) return "the robot reports motion disabled (" + opt.topics.armed_state + " is false): motion halted";
    const auto now = Clock::now();
    if (had_publishers && (sub_pose.getNumPublishers() == 0 || sub_wrench.getNumPublishers() == 0))
      lose(lk, "the robot node is gone (no publisher on " + opt.topics.state_pose + " or " + opt.topics.state_wrench + ")");
    const double age = std::max(std::chrono::duration<double>(now - pose_at).count(), std::chrono::duration<double>(now - wrench_at).count());
    if (age > opt.lost_s) lose(lk, "no measured pose or wrench for " + text::fmt_num(age, 2) + " s (limit " + text::fmt_num(opt.lost_s, 2) + " s)");
    if (age > opt.stale_s)
      return "robot state stale: no measured pose or wrench for " + text::fmt_num(age, 3) + " s (limit " + text::fmt_num(opt.stale_s, 3) +
             " s): motion halted";
    return "";
  }

  // Waits (mu held) until done() or the timeout; for a motion also until the state goes stale or the e-stop.
  // Returns "" when done, else why not.
  template <class Done>
  std::string wait(std::unique_lock<std::mutex>& lk, Done done, double timeout_s, const std::string& what, bool motion) {
    const auto until = Clock::now() + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(timeout_s));
    for (;;) {
      if (done()) return "";
      if (lost) throw DeviceLost("ROS robot lost: " + lost_reason);
      if (motion) {
        const std::string p = motion_problem(lk);
        if (!p.empty()) return p;
      } else if (had_publishers && sub_pose.getNumPublishers() == 0) {
        lose(lk, "the robot node is gone (no publisher on " + opt.topics.state_pose + ")");
      }
      if (Clock::now() > until) lose(lk, "no " + what + " within " + text::fmt_num(timeout_s, 1) + " s");
      cv.wait_for(lk, std::chrono::milliseconds(10));
    }
  }
};

namespace {

template <class M, class F>
ros::Subscriber subscribe(RosBackend::Impl& im, const std::string& topic, F handle) {
  return im.nh->subscribe<M>(topic, 50, [&im, topic, handle](const boost::shared_ptr<const M>& m) {
    rm::record(im.bag.get(), topic, *m, ros::Time::now());
    {
      std::lock_guard<std::mutex> lock(im.mu);
      handle(m);
    }
    im.cv.notify_all();
  }, ros::VoidConstPtr(), ros::TransportHints().tcpNoDelay());
}

json parse_json_string(const std::string& s, const std::string& topic) {
  std::string err;
  json j;
  if (!json_try_parse(s, j, err) || !j.is_object()) throw Error("message on " + topic + " is not a JSON object: " + text::clip(err.empty() ? s : err, 120));
  return j;
}

}  // namespace

RosBackend::RosBackend(const RosOptions& opt) : impl_(std::make_unique<Impl>()) {
  Impl& im = *impl_;
  im.opt = opt;
  const RosTopics& t = opt.topics;
  rm::init_ros(opt.master_uri, opt.node_name, true, false, opt.connect_timeout_s);
  im.nh = std::make_unique<ros::NodeHandle>();
  im.nh->setCallbackQueue(&im.queue);
  if (!opt.bag_path.empty()) im.bag = std::make_unique<BagWriter>(opt.bag_path);

  im.pub_pose = im.nh->advertise<geometry_msgs::PoseStamped>(t.command_pose, 10);
  im.pub_wrench = im.nh->advertise<geometry_msgs::WrenchStamped>(t.command_wrench, 10);
  im.pub_speed = im.nh->advertise<geometry_msgs::TwistStamped>(t.command_speed, 10);
  im.pub_sweep = im.nh->advertise<nav_msgs::Path>(t.sweep, 10);
  im.pub_us_trigger = im.nh->advertise<std_msgs::Header>(t.ultrasound_trigger, 10);
  im.pub_pc_trigger = im.nh->advertise<std_msgs::Header>(t.points_trigger, 10);
  im.pub_say = im.nh->advertise<std_msgs::String>(t.say, 10);
  im.pub_status_request = im.nh->advertise<std_msgs::Header>(t.patient_status_request, 10);
  im.pub_arm = im.nh->advertise<std_msgs::Bool>(t.arm, 1, true);
  im.pub_estop = im.nh->advertise<std_msgs::Bool>(t.estop, 1, true);
  im.pub_markers = im.nh->advertise<visualization_msgs::MarkerArray>(t.markers, 1, true);
  im.pub_steps = im.nh->advertise<std_msgs::String>(t.agent_steps, 50);
  im.pub_audit = im.nh->advertise<std_msgs::String>(t.audit, 50);

  im.sub_pose = subscribe<geometry_msgs::PoseStamped>(im, t.state_pose, [&im](const geometry_msgs::PoseStampedConstPtr& m) {
    try {
      im.pose = rm::from_msg(m->pose);
      im.have_pose = true;
      im.pose_at = Clock::now();
    } catch (const Error&) {  // a broken pose is not a fresh one: the state goes stale and motion halts
    }
  });
  im.sub_wrench = subscribe<geometry_msgs::WrenchStamped>(im, t.state_wrench, [&im](const geometry_msgs::WrenchStampedConstPtr& m) {
    if (!std::isfinite(m->wrench.force.z)) return;
    im.force_n = m->wrench.force.z;
    im.have_wrench = true;
    im.wrench_at = Clock::now();
  });
  im.subs.push_back(subscribe<std_msgs::Time>(im, t.destination_reached, [&im](const std_msgs::TimeConstPtr& m) { im.reached[rm::stamp_key(m->data)] = true; }));
  im.subs.push_back(subscribe<sensor_msgs::Image>(im, t.ultrasound_image, [&im](const sensor_msgs::ImageConstPtr& m) {
    im.images[rm::stamp_key(m->header.stamp)] = m;
    while (im.images.size() > 8) im.images.erase(im.images.begin());
    im.last_image = m;
    im.last_image_at = Clock::now();
  }));
  im.subs.push_back(subscribe<sensor_msgs::PointCloud2>(im, t.points, [&im](const sensor_msgs::PointCloud2ConstPtr& m) {
    im.clouds[rm::stamp_key(m->header.stamp)] = m;
    while (im.clouds.size() > 4) im.clouds.erase(im.clouds.begin());
    im.last_cloud = m;
    im.last_cloud_at = Clock::now();
  }));
  auto by_id = [](std::map<long, json>& into, const std::string& topic) {
    return [&into, topic](const std_msgs::StringConstPtr& m) {
      try {
        json j = parse_json_string(m->data, topic);
        if (j.contains("id") && j["id"].is_number_integer()) into[j["id"].get<long>()] = j;
      } catch (const Error&) {  // not ours to answer: the waiting call times out naming the topic
      }
    };
  };
  im.subs.push_back(subscribe<std_msgs::String>(im, t.patient_answer, by_id(im.answers, t.patient_answer)));
  im.subs.push_back(subscribe<std_msgs::String>(im, t.patient_status, by_id(im.statuses, t.patient_status)));
  im.subs.push_back(subscribe<std_msgs::Bool>(im, t.armed_state, [&im](const std_msgs::BoolConstPtr& m) { im.robot_armed = m->data; }));
  im.subs.push_back(subscribe<std_msgs::Bool>(im, t.estop, [&im](const std_msgs::BoolConstPtr& m) {
    if (m->data && !im.stopped) {
      im.stopped = true;
      im.armed = false;
      im.stop_reason = "e-stop on " + im.opt.topics.estop;
    }
  }));
  im.spinner = std::make_unique<ros::AsyncSpinner>(1, &im.queue);
  im.spinner->start();

  // Wait for the robot: its state flowing, and it subscribed to every command topic (a message published
  // before a subscriber connects is lost in ROS 1).
  std::unique_lock<std::mutex> lk(im.mu);
  const auto until = Clock::now() + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(opt.connect_timeout_s));
  for (;;) {
    std::vector<std::string> missing;
    if (!im.have_pose) missing.push_back("a measured pose on " + t.state_pose);
    if (!im.have_wrench) missing.push_back("a measured wrench on " + t.state_wrench);
    const std::pair<ros::Publisher*, const std::string*> needed[] = {
        {&im.pub_pose, &t.command_pose}, {&im.pub_wrench, &t.command_wrench}, {&im.pub_speed, &t.command_speed},
        {&im.pub_us_trigger, &t.ultrasound_trigger}, {&im.pub_pc_trigger, &t.points_trigger}, {&im.pub_say, &t.say},
        {&im.pub_status_request, &t.patient_status_request}, {&im.pub_arm, &t.arm}, {&im.pub_estop, &t.estop}};
    for (const auto& [p, name] : needed)
      if (p->getNumSubscribers() == 0) missing.push_back("a subscriber on " + *name);
    for (const ros::Subscriber& s : im.subs)
      if (s.getNumPublishers() == 0 && s.getTopic() != ros::names::resolve(t.estop)) missing.push_back("a publisher on " + s.getTopic());
    if (missing.empty()) break;
    if (Clock::now() > until) {
      lk.unlock();
      im.spinner->stop();
      throw DeviceLost("no ROS robot within " + text::fmt_num(opt.connect_timeout_s, 1) + " s: waiting for " + text::join(missing, ", "));
    }
    im.cv.wait_for(lk, std::chrono::milliseconds(20));
  }
  im.had_publishers = true;
  lk.unlock();
  const std::string ns = opt.ultrasound_params;
  if (!im.nh->getParam(ns + "/fov_rad", im.fov) || !im.nh->getParam(ns + "/radius_m", im.radius) || !im.nh->getParam(ns + "/depth_m", im.depth))
    throw Error("the probe geometry is not on the ROS parameter server: set " + ns + "/fov_rad, " + ns + "/radius_m and " + ns + "/depth_m");
  if (!(im.fov > 0 && im.fov < 3.2 && im.radius >= 0 && im.radius < 1 && im.depth > 0 && im.depth < 1))
    throw Error("the probe geometry on the parameter server is out of range: fov_rad " + text::fmt_num(im.fov, 4) + " (0, π], radius_m " +
                text::fmt_num(im.radius, 4) + " [0, 1), depth_m " + text::fmt_num(im.depth, 4) + " (0, 1)");
}

RosBackend::~RosBackend() {
  Impl& im = *impl_;
  try {
    if (!im.lost) {
      std_msgs::Bool off;
      off.data = false;
      im.send(im.pub_arm, im.opt.topics.arm, off, true);
    }
  } catch (...) {
  }
  if (im.spinner) im.spinner->stop();
  im.subs.clear();
  im.sub_pose.shutdown();
  im.sub_wrench.shutdown();
  try {
    if (im.bag) im.bag->close();
  } catch (...) {
  }
}

json RosBackend::robot_info() const {
  std::string name = "ROS robot";
  impl_->nh->getParam("/russ_robot/name", name);
  return {{"robot", name}, {"master", ros::master::getURI()}, {"state", impl_->opt.topics.state_pose}};
}

void RosBackend::arm() {
  Impl& im = *impl_;
  {
    std::lock_guard<std::mutex> lock(im.mu);
    if (im.stopped) return;
    im.armed = true;
  }
  std_msgs::Bool on;
  on.data = true;
  im.send(im.pub_arm, im.opt.topics.arm, on, true);
  std::unique_lock<std::mutex> lk(im.mu);
  im.wait(lk, [&] { return im.robot_armed; }, im.opt.reply_timeout_s, "armed state from the robot on " + im.opt.topics.armed_state, false);
}

bool RosBackend::armed() const {
  std::lock_guard<std::mutex> lock(impl_->mu);
  return impl_->armed && impl_->robot_armed;
}

void RosBackend::emergency_stop(const std::string& reason) {
  Impl& im = *impl_;
  {
    std::lock_guard<std::mutex> lock(im.mu);
    if (!im.stopped) {
      im.stopped = true;
      im.stop_reason = reason;
    }
    im.armed = false;
  }
  im.cv.notify_all();
  std_msgs::Bool stop;
  stop.data = true;
  im.send(im.pub_estop, im.opt.topics.estop, stop, true);
}

bool RosBackend::stopped() const {
  std::lock_guard<std::mutex> lock(impl_->mu);
  return impl_->stopped;
}
std::string RosBackend::stop_reason() const {
  std::lock_guard<std::mutex> lock(impl_->mu);
  return impl_->stop_reason;
}
bool RosBackend::lost() const {
  std::lock_guard<std::mutex> lock(impl_->mu);
  return impl_->lost;
}
long RosBackend::motion_commands_sent() const {
  std::lock_guard<std::mutex> lock(impl_->mu);
  return impl_->motion_sent;
}

void RosBackend::publish_event(const json& event) {
  Impl& im = *impl_;
  std_msgs::String s;
  s.data = event.dump(-1, ' ', false, json::error_handler_t::replace);
  if (event.value("event", "") == "step") im.send(im.pub_steps, im.opt.topics.agent_steps, s);
  else im.send(im.pub_audit, im.opt.topics.audit, s);
}

namespace {

visualization_msgs::Marker marker(const std::string& frame, int id, int type, double size, float r, float g, float b) {
  visualization_msgs::Marker m;
  m.header.frame_id = frame;
  m.header.stamp = ros::Time::now();
  m.ns = "russ";
  m.id = id;
  m.type = type;
  m.action = visualization_msgs::Marker::ADD;
  m.pose.orientation.w = 1;
  m.scale.x = m.scale.y = m.scale.z = size;
  m.color.r = r, m.color.g = g, m.color.b = b, m.color.a = 1.0f;
  return m;
}

geometry_msgs::Point point(const Vec3& v) {
  geometry_msgs::Point p;
  p.x = v.x(), p.y = v.y(), p.z = v.z();
  return p;
}

// The markers russ shows, ids 0–2: the planned sweep (probe path), its skin contact points, the latest RGB-D
// surface (subsampled, as float markers: RViz draws them whatever the cloud's field types). Each one replaces its
// slot; slots not yet filled are DELETE markers, and the whole array is republished (latched).
void update_marker(RosBackend::Impl& im, visualization_msgs::Marker m) {
  std::lock_guard<std::mutex> lock(im.mu);
  if (im.markers.markers.empty())
    for (int id = 0; id < 3; ++id) {
      visualization_msgs::Marker empty = marker(im.opt.base_frame, id, visualization_msgs::Marker::POINTS, 0.003, 1, 1, 1);
      empty.action = visualization_msgs::Marker::DELETE;
      im.markers.markers.push_back(empty);
    }
  im.markers.markers[size_t(m.id)] = std::move(m);
  im.send(im.pub_markers, im.opt.topics.markers, im.markers, true);
}

void publish_surface(RosBackend::Impl& im, const PointCloud& pc) {
  visualization_msgs::Marker surface = marker(im.opt.base_frame, 2, visualization_msgs::Marker::POINTS, 0.003, 0.75f, 0.75f, 0.7f);
  const size_t stride = std::max<size_t>(1, pc.points.size() / 8000);
  for (size_t i = 0; i < pc.points.size(); i += stride) surface.points.push_back(point(pc.points[i]));
  update_marker(im, std::move(surface));
}

}  // namespace

void RosBackend::publish_markers(const Trajectory& traj) {
  Impl& im = *impl_;
  visualization_msgs::Marker line = marker(im.opt.base_frame, 0, visualization_msgs::Marker::LINE_STRIP, 0.004, 0.1f, 0.6f, 1.0f);
  visualization_msgs::Marker contact = marker(im.opt.base_frame, 1, visualization_msgs::Marker::SPHERE_LIST, 0.008, 1.0f, 0.5f, 0.1f);
  for (const Waypoint& w : traj.waypoints) {
    line.points.push_back(point(w.pose.p));
    contact.points.push_back(point(w.surface_point));
  }
  update_marker(im, std::move(line));
  update_marker(im, std::move(contact));
}

Pose RosBackend::pose() const {
  std::lock_guard<std::mutex> lock(impl_->mu);
  return impl_->pose;
}

double RosBackend::measured_force_n() const {
  std::lock_guard<std::mutex> lock(impl_->mu);
  return impl_->force_n;
}

namespace {

// One motion command (pose + its wrench and speed under one stamp), then the wait for DestinationReached.
MotionResult command(RosBackend::Impl& im, const Pose& target, double speed_mm_s, double force_n) {
  std::unique_lock<std::mutex> lk(im.mu);
  const std::string problem = im.motion_problem(lk);
  if (!problem.empty()) return {false, problem};
  const ros::Time s = im.stamp();
  ++im.motion_sent;
  lk.unlock();
  geometry_msgs::TwistStamped speed;
  speed.header.stamp = s;
  speed.header.frame_id = im.opt.tool_frame;
  speed.twist.linear.x = speed_mm_s * 1e-3;
  geometry_msgs::WrenchStamped wrench;
  wrench.header = speed.header;
  wrench.wrench.force.z = force_n;
  geometry_msgs::PoseStamped pose;
  pose.header.stamp = s;
  pose.header.frame_id = im.opt.base_frame;
  pose.pose = rm::to_msg(target);
  im.send(im.pub_speed, im.opt.topics.command_speed, speed);
  im.send(im.pub_wrench, im.opt.topics.command_wrench, wrench);
  im.send(im.pub_pose, im.opt.topics.command_pose, pose);
  lk.lock();
  const uint64_t key = rm::stamp_key(s);
  const std::string why = im.wait(lk, [&] { return im.reached.count(key) > 0; }, im.opt.reply_timeout_s,
                                  "DestinationReached on " + im.opt.topics.destination_reached, true);
  im.reached.erase(key);
  if (!why.empty()) return {false, why};
  return {};
}

}  // namespace

MotionResult RosBackend::move_to(const Pose& target, double speed_mm_s) { return command(*impl_, target, speed_mm_s, 0.0); }

MotionResult RosBackend::follow(const Trajectory& traj, double speed_mm_s, double force_n, const std::function<void(size_t)>& at_waypoint) {
  Impl& im = *impl_;
  if (traj.waypoints.empty()) return {false, "the trajectory has no waypoints"};
  {
    std::unique_lock<std::mutex> lk(im.mu);
    const std::string problem = im.motion_problem(lk);
    if (!problem.empty()) return {false, problem};
  }
  publish_markers(traj);
  ros::Time s;
  {
    std::lock_guard<std::mutex> lock(im.mu);
    s = im.stamp();
  }
  im.send(im.pub_sweep, im.opt.topics.sweep, rm::trajectory_to_path(traj, im.opt.base_frame, s));
  for (size_t i = 0; i < traj.waypoints.size(); ++i) {
    const MotionResult r = command(im, traj.waypoints[i].pose, speed_mm_s, force_n);
    if (!r.ok) return {false, r.message + " (at waypoint " + std::to_string(i) + " of " + std::to_string(traj.waypoints.size()) + ")"};
    if (at_waypoint) at_waypoint(i);
  }
  return {};
}

namespace {

// Publishes a trigger and waits (lock held on return) for the answer with its stamp — or, streaming
// (trigger_frames false), for the first message to arrive after the request.
template <class Ptr>
Ptr triggered(RosBackend::Impl& im, std::unique_lock<std::mutex>& lk, ros::Publisher& trigger, const std::string& trigger_topic,
              const std::string& frame_id, const std::map<uint64_t, Ptr>& by_stamp, const Ptr& last, const Clock::time_point& last_at,
              const std::string& what) {
  if (im.lost) throw DeviceLost("ROS robot lost: " + im.lost_reason);
  const ros::Time s = im.stamp();
  const auto asked = Clock::now();
  lk.unlock();
  std_msgs::Header h;
  h.stamp = s;
  h.frame_id = frame_id;
  if (im.opt.trigger_frames) im.send(trigger, trigger_topic, h);
  lk.lock();
  const uint64_t key = rm::stamp_key(s);
  Ptr m;
  im.wait(lk, [&] {
    if (im.opt.trigger_frames) {
      auto it = by_stamp.find(key);
      if (it != by_stamp.end()) m = it->second;
    } else if (last && last_at > asked) {
      m = last;
    }
    return m != nullptr;
  }, im.opt.reply_timeout_s, what, false);
  return m;
}

}  // namespace

PointCloud RosBackend::capture() {
  Impl& im = *impl_;
  std::unique_lock<std::mutex> lk(im.mu);
  const sensor_msgs::PointCloud2ConstPtr m = triggered(im, lk, im.pub_pc_trigger, im.opt.topics.points_trigger, im.opt.base_frame, im.clouds,
                                                       im.last_cloud, im.last_cloud_at, "point cloud on " + im.opt.topics.points);
  lk.unlock();
  if (m->header.frame_id != im.opt.base_frame)
    throw Error("point cloud on " + im.opt.topics.points + " is in frame '" + text::clip(m->header.frame_id, 80) + "'; russ needs it in the base frame '" +
                im.opt.base_frame + "' (it does not look up tf)");
  PointCloud pc = rm::cloud_from_msg(*m);
  publish_surface(im, pc);
  return pc;
}

Pose RosBackend::camera_pose() const {
  const Pose tcp = pose();
  Pose c;
  c.R = tcp.R * impl_->opt.camera_in_tool.R;
  c.p = tcp.p + tcp.R * impl_->opt.camera_in_tool.p;
  return c;
}

UltrasoundFrame RosBackend::acquire() {
  Impl& im = *impl_;
  std::unique_lock<std::mutex> lk(im.mu);
  const sensor_msgs::ImageConstPtr m = triggered(im, lk, im.pub_us_trigger, im.opt.topics.ultrasound_trigger, im.opt.tool_frame, im.images,
                                                 im.last_image, im.last_image_at, "ultrasound image on " + im.opt.topics.ultrasound_image);
  UltrasoundFrame f;
  f.fov_rad = im.fov;
  f.radius_m = im.radius;
  f.depth_m = im.depth;
  f.probe_pose = im.pose;
  f.force_n = im.force_n;
  f.time_s = m->header.stamp.toSec();
  f.id = im.next_frame++;
  lk.unlock();
  rm::image_to_frame(*m, f);
  return f;
}

PatientAnswer RosBackend::say(const std::string& instruction, const std::string& message, double duration_s) {
  Impl& im = *impl_;
  std::unique_lock<std::mutex> lk(im.mu);
  if (im.lost) throw DeviceLost("ROS robot lost: " + im.lost_reason);
  const long id = im.next_request++;
  lk.unlock();
  std_msgs::String s;
  s.data = json{{"id", id}, {"instruction", instruction}, {"message", message}, {"duration_s", duration_s}}.dump(-1, ' ', false, json::error_handler_t::replace);
  im.send(im.pub_say, im.opt.topics.say, s);
  lk.lock();
  im.wait(lk, [&] { return im.answers.count(id) > 0; }, im.opt.reply_timeout_s + duration_s, "patient answer on " + im.opt.topics.patient_answer, false);
  const json a = im.answers[id];
  im.answers.erase(id);
  lk.unlock();
  PatientAnswer r;
  r.complied = a.value("complied", false);
  r.breath_held = a.value("breath_held", false);
  r.position = a.value("position", std::string());
  r.words = a.value("words", std::string());
  return r;
}

PatientStatus RosBackend::status() {
  Impl& im = *impl_;
  std::unique_lock<std::mutex> lk(im.mu);
  if (im.lost) throw DeviceLost("ROS robot lost: " + im.lost_reason);
  const long id = im.next_request++;
  lk.unlock();
  std_msgs::Header h;
  h.seq = uint32_t(id);
  h.stamp = ros::Time::now();
  h.frame_id = std::to_string(id);  // the request id the answer echoes (roscpp may renumber seq)
  im.send(im.pub_status_request, im.opt.topics.patient_status_request, h);
  lk.lock();
  im.wait(lk, [&] { return im.statuses.count(id) > 0; }, im.opt.reply_timeout_s, "patient status on " + im.opt.topics.patient_status, false);
  const json a = im.statuses[id];
  im.statuses.erase(id);
  PatientStatus r;
  r.breath_held = a.value("breath_held", false);
  r.moved = a.value("moved", false);
  return r;
}

}  // namespace russ::rt
