// bridge_peer — a robot for the bridge tests: listens on 127.0.0.1, speaks russ-bridge-v1 (docs/bridge.md)
// and plays the robot with the simulator (SimBackend for one seed and guideline setup). It enforces the
// robot side of the protocol (no motion unless armed, stop halts and disarms, a lost connection stops the
// arm) and logs every motion it executes as JSON lines, so tests can check what crossed the bridge.
//   bridge_peer --seed S --position supine --organ kidney --side right --log F [--drop-after-waypoints K]
// prints "PORT <n>" on stdout once it listens, serves one connection and exits.
#include <sys/socket.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>

#include "runtime/bridge.h"
#include "agent/sim_backend.h"

using nlohmann::json;
using namespace russ::rt;

namespace {

struct Abort {
  std::string why;
};

struct Peer {
  SimBackend sim;
  LineSocket sock;
  std::ofstream log;
  bool armed = false;
  bool halted = false;
  long drop_after = -1;  // close the connection after this many executed waypoints (a robot-side failure)
  long waypoints_done = 0;

  Peer(uint64_t seed, const std::string& pos, const std::string& organ, const std::string& side, const std::string& log_path)
      : sim(seed, pos, organ, side), log(log_path) {}

  void note(json j) {
    log << j.dump() << "\n";
    log.flush();
  }
  void reply(long id, json r) {
    r["id"] = id;
    if (!r.contains("ok")) r["ok"] = true;
    sock.send(r);
  }
  void refuse(long id, const std::string& why) { reply(id, {{"ok", false}, {"error", why}}); }

  // Handles one non-follow request; returns false on "bye".
  bool handle(const json& m) {
    const std::string op = m.value("op", "");
    const long id = m.value("id", -1L);
    if (op == "stop") {
      halted = true;
      armed = false;
      note({{"event", "stop"}, {"reason", m.value("reason", "")}});
      return true;
    }
    if (op == "bye") return false;
    if (op == "hello") reply(id, {{"protocol", kBridgeProtocol}, {"robot", "bridge_peer (simulator)"}});
    else if (op == "arm") {
      armed = true;
      halted = false;
      note({{"event", "armed"}});
      reply(id, json::object());
    } else if (op == "state") reply(id, {{"pose", pose_to_json(sim.pose())}, {"force_n", sim.measured_force_n()}, {"armed", armed}, {"halted", halted}});
    else if (op == "move_to") {
      if (!armed) return refuse(id, "not armed"), true;
      const Pose target = pose_from_json(m.at("pose"));
      note({{"event", "move_to"}, {"pose", pose_to_json(target)}, {"speed_mm_s", m.at("speed_mm_s")}});
      sim.move_to(target, m.at("speed_mm_s").get<double>());
      reply(id, json::object());
    } else if (op == "follow") follow(m);
    else if (op == "capture") reply(id, cloud_to_json(sim.capture()));
    else if (op == "camera_pose") reply(id, {{"pose", pose_to_json(sim.camera_pose())}});
    else if (op == "acquire") reply(id, frame_to_json(sim.acquire()));
    else if (op == "say") {
      const PatientAnswer a = sim.say(m.at("instruction"), m.value("message", ""), m.at("duration_s").get<double>());
      reply(id, {{"complied", a.complied}, {"breath_held", a.breath_held}, {"position", a.position}, {"words", a.words}});
    } else if (op == "patient_status") {
      const PatientStatus s = sim.status();
      reply(id, {{"breath_held", s.breath_held}, {"moved", s.moved}});
    } else refuse(id, "unknown op '" + op + "'");
    return true;
  }

  void follow(const json& m) {
    const long id = m.value("id", -1L);
    if (!armed) return refuse(id, "not armed");
    const Trajectory traj = trajectory_from_json(m.at("trajectory"));
    note({{"event", "follow"}, {"waypoints", traj.waypoints.size()}, {"force_n", m.at("force_n")}, {"speed_mm_s", m.at("speed_mm_s")}});
    try {
      sim.follow(traj, m.at("speed_mm_s").get<double>(), m.at("force_n").get<double>(), [&](size_t i) {
        ++waypoints_done;
        note({{"event", "waypoint"}, {"index", i}});
        if (drop_after >= 0 && waypoints_done >= drop_after) {
          sock.close();
          throw Abort{"dropped"};
        }
        reply(id, {{"event", "waypoint"}, {"index", i}, {"pose", pose_to_json(sim.pose())}, {"force_n", sim.measured_force_n()}});
        for (;;) {  // serve requests (frames) until russ says continue or stop
          json c;
          if (!sock.receive(c, -1)) throw Abort{"connection lost"};
          const std::string op = c.value("op", "");
          if (op == "continue") return;
          if (op == "stop") {
            handle(c);
            throw Abort{"stopped"};
          }
          if (op == "follow" || op == "move_to") {
            refuse(c.value("id", -1L), "a sweep is in progress");
            continue;
          }
          if (!handle(c)) throw Abort{"bye"};
        }
      });
    } catch (const Abort& a) {
      halted = true;
      armed = false;
      note({{"event", "halted"}, {"reason", a.why}, {"waypoints_done", waypoints_done}});
      if (sock.open()) refuse(id, a.why);
      return;
    }
    note({{"event", "follow_done"}});
    reply(id, {{"waypoints", traj.waypoints.size()}});
  }
};

}  // namespace

int main(int argc, char** argv) {
  uint64_t seed = 1;
  std::string pos = "supine", organ = "kidney", side = "right", log_path = "/dev/null";
  long drop_after = -1;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string k = argv[i], v = argv[i + 1];
    if (k == "--seed") seed = std::stoull(v);
    else if (k == "--position") pos = v;
    else if (k == "--organ") organ = v;
    else if (k == "--side") side = v;
    else if (k == "--log") log_path = v;
    else if (k == "--drop-after-waypoints") drop_after = std::stol(v);
    else {
      std::fprintf(stderr, "bridge_peer: unknown option %s\n", k.c_str());
      return 2;
    }
  }
  try {
    Peer peer(seed, pos, organ, side, log_path);
    peer.drop_after = drop_after;
    int port = 0;
    const int lfd = LineSocket::listen_tcp("127.0.0.1", port);
    std::printf("PORT %d\n", port);
    std::fflush(stdout);
    const int fd = ::accept(lfd, nullptr, nullptr);
    ::close(lfd);
    if (fd < 0) return 1;
    peer.sock.reset(fd);
    for (;;) {
      json m;
      if (!peer.sock.receive(m, -1)) {
        peer.halted = true;
        peer.armed = false;
        peer.note({{"event", "connection_lost"}, {"motion", "stopped"}});
        return 0;
      }
      if (!peer.handle(m)) {
        peer.note({{"event", "bye"}});
        return 0;
      }
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bridge_peer: %s\n", e.what());
    return 1;
  }
}
