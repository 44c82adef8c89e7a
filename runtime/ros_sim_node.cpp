// The simulated robot behind russ's ROS topics (`russ sim robot-node`, see ros_backend.h and docs/ros.md):
// one SimBackend, served single-threaded by ros::spin. A motion command executes once its pose, wrench and
// speed (same stamp) have all arrived; a contact command waits for the sweep (nav_msgs/Path) it belongs to,
// whichever order the topics delivered them in; the sweep runs through SimBackend::begin_sweep / sweep_to, so
// the world evolves exactly as SimBackend::follow would make it.
#include <csignal>
#include <fstream>
#include <map>
#include <optional>

#include <geometry_msgs/TwistStamped.h>
#include <geometry_msgs/WrenchStamped.h>
#include <std_msgs/Bool.h>
#include <std_msgs/Header.h>
#include <std_msgs/String.h>
#include <std_msgs/Time.h>

#include "agent/sim_backend.h"
#include "common/error.h"
#include "common/json_util.h"
#include "runtime/ros_backend.h"
#include "runtime/ros_msgs.h"

namespace russ::rt {

using nlohmann::json;
namespace rm = ros_msgs;

namespace {

void on_sigterm(int) { ros::requestShutdown(); }

struct PendingCommand {
  std::optional<Pose> pose;
  std::optional<double> force_n, speed_mm_s;
  bool complete() const { return pose && force_n && speed_mm_s; }
};

struct SimNode {
  SimRobotNodeOptions opt;
  SimBackend sim;
  ros::NodeHandle nh;
  ros::Publisher pub_pose, pub_wrench, pub_reached, pub_image, pub_points, pub_answer, pub_status, pub_armed;
  std::vector<ros::Subscriber> subs;
  ros::WallTimer timer, resume;
  std::ofstream log;
  bool armed = false, halted = false, state_stopped = false;
  std::map<uint64_t, PendingCommand> pending;          // by stamp
  std::map<uint64_t, nav_msgs::Path> sweeps;           // announced, by stamp
  bool sweeping = false;                               // a sweep begun and not finished
  size_t sweep_next = 0, sweep_size = 0;
  long waypoints_done = 0;

  SimNode(const SimRobotNodeOptions& o) : opt(o), sim(o.seed, o.position, o.organ, o.side) {
    if (!o.log_path.empty()) {
      log.open(o.log_path, std::ios::app);
      if (!log) throw Error("cannot write the node log " + o.log_path);
    }
  }

  void note(json j) {
    if (!log.is_open()) return;
    log << j.dump() << "\n";
    log.flush();
  }

  void publish_state() {
    if (state_stopped) return;
    const ros::Time now = ros::Time::now();
    geometry_msgs::PoseStamped p;
    p.header.stamp = now;
    p.header.frame_id = opt.base_frame;
    p.pose = rm::to_msg(sim.pose());
    geometry_msgs::WrenchStamped w;
    w.header.stamp = now;
    w.header.frame_id = "iiwa_link_ee";
    w.wrench.force.z = sim.measured_force_n();
    pub_pose.publish(p);
    pub_wrench.publish(w);
  }

  void publish_armed() {
    std_msgs::Bool b;
    b.data = armed && !halted;
    pub_armed.publish(b);
  }

  void reached(const ros::Time& stamp) {
    publish_state();
    std_msgs::Time t;
    t.data = stamp;
    pub_reached.publish(t);
  }

  void fault_check() {
    if (opt.stale_after_waypoints >= 0 && waypoints_done >= opt.stale_after_waypoints && !state_stopped) {
      state_stopped = true;
      opt.stale_after_waypoints = -1;  // once
      note({{"event", "fault"}, {"fault", "state_stopped"}, {"waypoints_done", waypoints_done}, {"for_s", opt.stale_for_s}});
      if (opt.stale_for_s >= 0)
        resume = nh.createWallTimer(ros::WallDuration(std::max(0.001, opt.stale_for_s)), [this](const ros::WallTimerEvent&) {
          state_stopped = false;
          note({{"event", "fault_over"}, {"fault", "state_stopped"}});
        }, true);
    }
    if (opt.exit_after_waypoints >= 0 && waypoints_done >= opt.exit_after_waypoints) {
      note({{"event", "fault"}, {"fault", "exit"}, {"waypoints_done", waypoints_done}});
      std::_Exit(3);  // a crash: no goodbye, no more messages
    }
  }

  // Executes the oldest complete command, if it may run now.
  void try_execute() {
    while (!pending.empty()) {
      auto it = pending.begin();
      if (!it->second.complete()) return;
      const uint64_t key = it->first;
      const ros::Time stamp(uint32_t(key >> 32), uint32_t(key & 0xffffffffu));
      const PendingCommand c = it->second;
      if (!armed || halted) {
        note({{"event", "refused"}, {"reason", halted ? "halted" : "not armed"}});
        pending.erase(it);
        continue;  // no DestinationReached: russ sees the armed state and stops waiting
      }
      if (*c.force_n > 0) {  // a sweep waypoint: needs its sweep
        if (!sweeping) {
          auto s = sweeps.upper_bound(key);
          if (s == sweeps.begin()) return;  // its Path has not arrived yet
          --s;
          const Trajectory traj = rm::path_to_trajectory(s->second);
          const MotionResult r = sim.begin_sweep(traj, *c.speed_mm_s, *c.force_n);
          sweeps.erase(sweeps.begin(), std::next(s));
          if (!r.ok) {
            note({{"event", "refused"}, {"reason", r.message}});
            pending.erase(it);
            continue;
          }
          sweeping = true;
          sweep_size = traj.waypoints.size();
          sweep_next = 0;
          note({{"event", "sweep"}, {"waypoints", sweep_size}, {"force_n", *c.force_n}, {"speed_mm_s", *c.speed_mm_s}});
        }
        sim.sweep_to(sweep_next);
        note({{"event", "waypoint"}, {"index", sweep_next}});
        ++sweep_next;
        ++waypoints_done;
        pending.erase(it);
        fault_check();
        reached(stamp);
        if (sweep_next >= sweep_size) {
          sweeping = false;
          note({{"event", "sweep_done"}});
        }
      } else {
        sweeping = false;
        note({{"event", "move_to"}, {"speed_mm_s", *c.speed_mm_s}});
        sim.move_to(*c.pose, *c.speed_mm_s);
        pending.erase(it);
        reached(stamp);
      }
    }
  }

  PendingCommand& slot(const ros::Time& t) {
    if (pending.size() > 64) pending.erase(pending.begin());  // a flood of unpaired parts is dropped, oldest first
    return pending[rm::stamp_key(t)];
  }

  void setup() {
    const RosTopics& t = opt.topics;
    nh.setParam(opt.ultrasound_params + "/fov_rad", sim.probe_spec().fov_rad);
    nh.setParam(opt.ultrasound_params + "/radius_m", sim.probe_spec().radius_m);
    nh.setParam(opt.ultrasound_params + "/depth_m", sim.probe_spec().depth_m);
    nh.setParam("/russ_robot/name", std::string("russ sim robot-node (simulator, seed ") + std::to_string(opt.seed) + ")");
    const ros::TransportHints hints = ros::TransportHints().tcpNoDelay();
    pub_pose = nh.advertise<geometry_msgs::PoseStamped>(t.state_pose, 10);
    pub_wrench = nh.advertise<geometry_msgs::WrenchStamped>(t.state_wrench, 10);
    pub_reached = nh.advertise<std_msgs::Time>(t.destination_reached, 10);
    pub_image = nh.advertise<sensor_msgs::Image>(t.ultrasound_image, 4);
    pub_points = nh.advertise<sensor_msgs::PointCloud2>(t.points, 2);
    pub_answer = nh.advertise<std_msgs::String>(t.patient_answer, 10);
    pub_status = nh.advertise<std_msgs::String>(t.patient_status, 10);
    pub_armed = nh.advertise<std_msgs::Bool>(t.armed_state, 1, true);
    publish_armed();

    subs.push_back(nh.subscribe<geometry_msgs::PoseStamped>(t.command_pose, 50, [this](const geometry_msgs::PoseStampedConstPtr& m) {
      try {
        slot(m->header.stamp).pose = rm::from_msg(m->pose);
      } catch (const Error& e) {
        note({{"event", "refused"}, {"reason", e.what()}});
        return;
      }
      try_execute();
    }, ros::VoidConstPtr(), hints));
    subs.push_back(nh.subscribe<geometry_msgs::WrenchStamped>(t.command_wrench, 50, [this](const geometry_msgs::WrenchStampedConstPtr& m) {
      slot(m->header.stamp).force_n = m->wrench.force.z;
      try_execute();
    }, ros::VoidConstPtr(), hints));
    subs.push_back(nh.subscribe<geometry_msgs::TwistStamped>(t.command_speed, 50, [this](const geometry_msgs::TwistStampedConstPtr& m) {
      slot(m->header.stamp).speed_mm_s = m->twist.linear.x * 1e3;
      try_execute();
    }, ros::VoidConstPtr(), hints));
    subs.push_back(nh.subscribe<nav_msgs::Path>(t.sweep, 10, [this](const nav_msgs::PathConstPtr& m) {
      sweeps[rm::stamp_key(m->header.stamp)] = *m;
      try_execute();
    }, ros::VoidConstPtr(), hints));
    subs.push_back(nh.subscribe<std_msgs::Header>(t.ultrasound_trigger, 10, [this](const std_msgs::HeaderConstPtr& m) {
      const UltrasoundFrame f = sim.acquire();
      pub_image.publish(rm::frame_to_image(f, "probe", m->stamp));
    }, ros::VoidConstPtr(), hints));
    subs.push_back(nh.subscribe<std_msgs::Header>(t.points_trigger, 10, [this](const std_msgs::HeaderConstPtr& m) {
      const PointCloud pc = sim.capture();
      pub_points.publish(rm::cloud_to_msg(pc, opt.base_frame, m->stamp));
    }, ros::VoidConstPtr(), hints));
    subs.push_back(nh.subscribe<std_msgs::String>(t.say, 10, [this](const std_msgs::StringConstPtr& m) {
      json j;
      std::string err;
      if (!json_try_parse(m->data, j, err) || !j.is_object() || !j.contains("id")) return note({{"event", "bad_say"}, {"error", err}});
      const PatientAnswer a = sim.say(j.value("instruction", ""), j.value("message", ""), j.value("duration_s", 0.0));
      std_msgs::String s;
      s.data = json{{"id", j["id"]}, {"complied", a.complied}, {"breath_held", a.breath_held}, {"position", a.position}, {"words", a.words}}.dump();
      pub_answer.publish(s);
    }, ros::VoidConstPtr(), hints));
    subs.push_back(nh.subscribe<std_msgs::Header>(t.patient_status_request, 10, [this](const std_msgs::HeaderConstPtr& m) {
      const PatientStatus st = sim.status();
      long id = 0;
      try {
        id = std::stol(m->frame_id);
      } catch (...) {
        return note({{"event", "bad_status_request"}, {"frame_id", m->frame_id}});
      }
      std_msgs::String s;
      s.data = json{{"id", id}, {"breath_held", st.breath_held}, {"moved", st.moved}}.dump();
      pub_status.publish(s);
    }, ros::VoidConstPtr(), hints));
    subs.push_back(nh.subscribe<std_msgs::Bool>(t.arm, 1, [this](const std_msgs::BoolConstPtr& m) {
      if (m->data && !halted) armed = true;
      if (!m->data) armed = false;
      note({{"event", m->data ? "armed" : "disarmed"}});
      publish_armed();
    }, ros::VoidConstPtr(), hints));
    subs.push_back(nh.subscribe<std_msgs::Bool>(t.estop, 1, [this](const std_msgs::BoolConstPtr& m) {
      if (!m->data) return;
      halted = true;
      armed = false;
      pending.clear();
      sweeping = false;
      note({{"event", "estop"}, {"waypoints_done", waypoints_done}});
      publish_armed();
    }, ros::VoidConstPtr(), hints));
    timer = nh.createWallTimer(ros::WallDuration(1.0 / opt.rate_hz), [this](const ros::WallTimerEvent&) { publish_state(); });
  }
};

}  // namespace

int run_sim_robot_node(const SimRobotNodeOptions& opt) {
  if (!(opt.rate_hz >= 1 && opt.rate_hz <= 10000)) throw Error("--rate-hz must be in [1, 10000], not " + std::to_string(opt.rate_hz));
  rm::init_ros(opt.master_uri, opt.node_name, false, true, 10);
  std::signal(SIGTERM, on_sigterm);
  SimNode node(opt);
  node.setup();
  node.note({{"event", "up"}, {"seed", opt.seed}, {"position", opt.position}, {"organ", opt.organ}, {"side", opt.side}});
  ros::spin();
  node.note({{"event", "down"}, {"waypoints_done", node.waypoints_done}});
  return 0;
}

}  // namespace russ::rt
