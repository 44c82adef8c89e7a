// Robot bridge tests against a real peer process (tests/runtime/bridge_peer.cpp: the simulator behind
// russ-bridge-v1 on a TCP port): a full expert scan through the bridge gives the simulator's own episode;
// a connection dropped mid-trajectory (by either side) stops the arm and ends the episode as Stopped; an
// unarmed robot never moves; an unsafe command never crosses the bridge; an emergency stop halts a sweep.
#include <gtest/gtest.h>

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <sstream>
#include <thread>

#include "common/files.h"
#include "common/text.h"
#include "eval/evaluate.h"
#include "guidelines/handbook.h"
#include "runtime/bridge.h"
#include "runtime/deploy.h"
#include "agent/expert.h"
#include "runtime/operator.h"
#include "agent/scan.h"
#include "agent/sim_backend.h"

using namespace russ;
using namespace russ::rt;
using nlohmann::json;

namespace {

const Handbook& handbook() {
  static const Handbook hb = Handbook::load(RUSS_DEFAULT_HANDBOOK);
  return hb;
}

std::string temp_dir(const std::string& name) {
  const auto p = std::filesystem::temp_directory_path() / ("russ_bridge_test_" + name + "_" + std::to_string(::getpid()));
  std::filesystem::remove_all(p);
  std::filesystem::create_directories(p);
  return p.string();
}

// A bridge_peer process for one guideline's patient setup; killed (if still alive) on destruction.
struct PeerProcess {
  pid_t pid = -1;
  int port = 0;
  std::string log;

  PeerProcess(const Guideline& g, uint64_t seed, const std::string& dir, long drop_after = -1) {
    log = dir + "/peer.jsonl";
    int out[2];
    EXPECT_EQ(::pipe(out), 0);
    pid = ::fork();
    if (pid == 0) {
      ::dup2(out[1], 1);
      ::close(out[0]);
      const std::string s = std::to_string(seed), d = std::to_string(drop_after);
      ::execl(RUSS_BRIDGE_PEER, RUSS_BRIDGE_PEER, "--seed", s.c_str(), "--position", g.patient_position.c_str(), "--organ",
              g.organ.c_str(), "--side", g.side.c_str(), "--log", log.c_str(), "--drop-after-waypoints", d.c_str(), (char*)nullptr);
      ::_exit(127);
    }
    ::close(out[1]);
    FILE* f = ::fdopen(out[0], "r");
    char line[64] = {0};
    if (std::fgets(line, sizeof line, f)) std::sscanf(line, "PORT %d", &port);
    std::fclose(f);
    EXPECT_GT(port, 0) << "bridge_peer did not start";
  }
  // Waits for the peer to exit (it does when its one connection ends).
  int wait() {
    int status = 0;
    if (pid > 0) ::waitpid(pid, &status, 0);
    pid = -1;
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  }
  ~PeerProcess() {
    if (pid > 0) {
      ::kill(pid, SIGKILL);
      ::waitpid(pid, nullptr, 0);
    }
  }
  std::vector<json> events() const {
    std::vector<json> v;
    for (const auto& l : text::split(read_file(log), '\n'))
      if (!text::trim(l).empty()) v.push_back(json::parse(l));
    return v;
  }
  long count(const std::string& event) const {
    long n = 0;
    for (const json& e : events()) n += e.value("event", "") == event;
    return n;
  }
  BridgeOptions options() const {
    BridgeOptions o;
    o.port = port;
    o.reply_timeout_s = 20;
    return o;
  }
};

DeployOptions bridge_run(const PeerProcess& peer, const std::string& guideline, const std::string& out_dir) {
  DeployOptions o;
  o.guideline = guideline;
  o.backend = "bridge";
  o.bridge = peer.options();
  o.arm = true;
  o.estop_signals = false;
  o.estop_terminal = false;
  o.voice = "off";
  o.out_dir = out_dir;
  return o;
}

std::vector<std::string> observations(const Episode& ep) {
  std::vector<std::string> v;
  for (const StepRecord& s : ep.history.steps) v.push_back(s.observation);
  return v;
}

// The steps of a guideline's expert episode up to (not including) its first sweep.
std::vector<ToolCall> calls_before_first_sweep(const Guideline& g, uint64_t seed) {
  SimBackend sim(seed, g.patient_position, g.organ, g.side);
  ToolBox tools(handbook().catalog, sim.devices(), population_atlas(), g.patient_position);
  ExpertPolicy expert;
  EpisodeOptions eo;
  eo.max_steps = 8;
  const Episode ep = run_episode(expert, tools, handbook().catalog, g, g.queries.front(), eo);
  std::vector<ToolCall> calls;
  for (const StepRecord& s : ep.history.steps) {
    if (s.call->name == "execute_robot" && s.call->arguments.value("target", "") == "trajectory") break;
    calls.push_back(*s.call);
  }
  return calls;
}

// A peer, an armed bridge to it and a ToolBox that has run the expert's steps up to the first sweep
// (RGB-D capture, planning): the trajectory is ready to be swept.
struct ReadyToSweep {
  PeerProcess peer;
  BridgeBackend robot;
  ToolBox tools;
  ReadyToSweep(const Guideline& g, uint64_t seed, const std::string& dir)
      : peer(g, seed, dir), robot(peer.options()), tools(handbook().catalog, robot.devices(), population_atlas(), g.patient_position) {
    robot.arm();
    for (const ToolCall& c : calls_before_first_sweep(g, seed)) EXPECT_EQ(tools.run(c).status, "ok") << c.name;
  }
};

}  // namespace

TEST(Bridge, FullExpertScanThroughThePeerIsTheSimulatorsEpisode) {
  const Guideline& g = handbook().get("kidney_right_flank");
  const uint64_t seed = 4242;
  const ScanOutcome direct = run_sim_scan(handbook(), g, seed);
  ASSERT_EQ(direct.episode.end, EpisodeEnd::Finished);

  const std::string dir = temp_dir("full");
  PeerProcess peer(g, seed, dir);
  ExpertPolicy expert;
  std::istringstream in;
  std::ostringstream out;
  const DeployResult res = run_deployed(handbook(), expert, bridge_run(peer, g.id, dir + "/run"), in, out);
  EXPECT_EQ(res.episode.end, EpisodeEnd::Finished) << out.str();
  EXPECT_EQ(res.episode.finish_status, direct.episode.finish_status);
  EXPECT_EQ(observations(res.episode), observations(direct.episode));  // the same world through the wire
  EXPECT_GT(peer.count("follow_done"), 0);
  EXPECT_EQ(peer.count("armed"), 1);
  EXPECT_EQ(peer.wait(), 0);
  // The audit log and the report exist and carry every step.
  long steps = 0;
  for (const auto& l : text::split(read_file(dir + "/run/audit.jsonl"), '\n'))
    if (!text::trim(l).empty()) steps += json::parse(l).value("event", "") == "step";
  EXPECT_EQ(steps, long(res.episode.history.steps.size()));
  const std::string report = read_file(dir + "/run/report.md");
  EXPECT_NE(report.find("| armed_by | --arm flag |"), std::string::npos);
  EXPECT_NE(report.find("refine_trajectory"), std::string::npos);
}

TEST(Bridge, RussDroppingTheConnectionMidTrajectoryStopsTheArm) {
  const Guideline& g = handbook().get("kidney_right_flank");
  ReadyToSweep r(g, 7, temp_dir("drop_client"));
  PeerProcess& peer = r.peer;
  BridgeBackend& robot = r.robot;
  ToolBox& tools = r.tools;
  const Trajectory traj = tools.state().trajectory;
  ASSERT_GT(traj.waypoints.size(), 5u);
  size_t reached = 0;
  EXPECT_THROW(robot.follow(traj, 20, 5,
                            [&](size_t i) {
                              reached = i + 1;
                              if (reached == 3) robot.disconnect();  // russ goes away mid-sweep
                            }),
               DeviceLost);
  EXPECT_EQ(peer.wait(), 0);
  EXPECT_EQ(reached, 3u);
  EXPECT_EQ(peer.count("waypoint"), 3);  // the arm went no further than where the connection ended
  EXPECT_EQ(peer.count("follow_done"), 0);
  bool halted = false;
  for (const json& e : peer.events())
    if (e.value("event", "") == "halted") halted = e["reason"] == "connection lost" && e["waypoints_done"] == 3;
  EXPECT_TRUE(halted);
  EXPECT_THROW(robot.move_to(robot.pose(), 10), DeviceLost);  // and nothing more is sent
}

TEST(Bridge, TheRobotDroppingTheConnectionEndsTheEpisodeAsStopped) {
  const Guideline& g = handbook().get("kidney_right_flank");
  const std::string dir = temp_dir("drop_robot");
  PeerProcess peer(g, 11, dir, /*drop_after=*/4);
  ExpertPolicy expert;
  std::istringstream in;
  std::ostringstream out;
  const DeployResult res = run_deployed(handbook(), expert, bridge_run(peer, g.id, dir + "/run"), in, out);
  EXPECT_EQ(res.episode.end, EpisodeEnd::Stopped);
  EXPECT_NE(res.episode.stop_reason.find("connection"), std::string::npos) << res.episode.stop_reason;
  const StepRecord& last = res.episode.history.steps.back();
  ASSERT_TRUE(last.call);
  EXPECT_EQ(last.call->name, "execute_robot");  // the sweep during which it happened was the last step
  EXPECT_EQ(last.result["status"], "failed");
  EXPECT_EQ(peer.count("waypoint"), 4);
  EXPECT_EQ(res.summary["end"], "stopped");
  EXPECT_NE(read_file(dir + "/run/report.md").find("stopped"), std::string::npos);
}

TEST(Bridge, AnUnarmedRobotNeverMoves) {
  const Guideline& g = handbook().get("kidney_right_flank");
  const std::string dir = temp_dir("unarmed");
  {  // the operator does not type START: no examination starts
    PeerProcess peer(g, 5, dir);
    ExpertPolicy expert;
    DeployOptions o = bridge_run(peer, g.id, dir + "/run");
    o.arm = false;
    std::istringstream in("no thanks\n");
    std::ostringstream out;
    const DeployResult res = run_deployed(handbook(), expert, o, in, out);
    EXPECT_NE(out.str().find("Not armed"), std::string::npos);
    EXPECT_EQ(res.episode.end, EpisodeEnd::Stopped);
    EXPECT_EQ(res.episode.history.steps.size(), 0u);
    EXPECT_EQ(res.summary["motion_commands"], 0);
    EXPECT_EQ(peer.wait(), 0);
    EXPECT_EQ(peer.count("armed") + peer.count("move_to") + peer.count("follow"), 0);
  }
  {  // the backend's own gate: tools on an unarmed bridge move nothing and say so
    PeerProcess peer(g, 5, dir);
    BridgeBackend robot(peer.options());
    ToolBox tools(handbook().catalog, robot.devices(), population_atlas(), g.patient_position);
    for (const ToolCall& c : calls_before_first_sweep(g, 5)) {
      const ToolResult r = tools.run(c);
      if (c.name == "execute_robot") EXPECT_NE(r.observation.find("not armed"), std::string::npos) << r.observation;
    }
    EXPECT_EQ(robot.motion_commands_sent(), 0);
    robot.disconnect();
    EXPECT_EQ(peer.wait(), 0);
    EXPECT_EQ(peer.count("move_to") + peer.count("follow") + peer.count("waypoint"), 0);
  }
  {  // and the robot side refuses motion that was never armed, whatever a client sends
    PeerProcess peer(g, 5, dir);
    LineSocket raw(LineSocket::connect_tcp("127.0.0.1", peer.port, 5));
    ASSERT_TRUE(raw.send({{"id", 1}, {"op", "move_to"}, {"pose", pose_to_json(Pose{})}, {"speed_mm_s", 10}}));
    json reply;
    ASSERT_TRUE(raw.receive(reply, 10));
    EXPECT_EQ(reply["ok"], false);
    EXPECT_EQ(reply["error"], "not armed");
    raw.close();
    EXPECT_EQ(peer.wait(), 0);
    EXPECT_EQ(peer.count("move_to"), 0);
  }
}

TEST(Bridge, AnUnsafeCommandNeverCrossesTheBridge) {
  const Guideline& g = handbook().get("kidney_right_flank");
  ReadyToSweep r(g, 9, temp_dir("unsafe"));
  PeerProcess& peer = r.peer;
  BridgeBackend& robot = r.robot;
  ToolBox& tools = r.tools;
  const long moves_before = peer.count("move_to");
  const long sent_before = robot.motion_commands_sent();
  // Schema-valid but unsafe: 30 N exceeds the 25 N hard stop, 100 mm/s the 50 mm/s contact speed.
  const ToolResult force = tools.run({"execute_robot", {{"target", "trajectory"}, {"purpose", "scan"}, {"speed_mm_s", 20}, {"force_n", 30}}});
  const ToolResult speed = tools.run({"execute_robot", {{"target", "trajectory"}, {"purpose", "scan"}, {"speed_mm_s", 100}, {"force_n", 5}}});
  EXPECT_EQ(force.status, "refused");
  EXPECT_EQ(speed.status, "refused");
  EXPECT_TRUE(text::starts_with(force.observation, "Safety supervisor refused")) << force.observation;
  // Outside the workspace, straight at the arm.
  SafeArm safe(robot, tools.supervisor());
  Pose far = robot.pose();
  far.p.z() = 2.5;
  EXPECT_FALSE(safe.move_to(far, 50).ok);
  EXPECT_EQ(robot.motion_commands_sent(), sent_before);
  robot.disconnect();
  EXPECT_EQ(peer.wait(), 0);
  EXPECT_EQ(peer.count("follow"), 0);
  EXPECT_EQ(peer.count("move_to"), moves_before);
}

TEST(Bridge, EmergencyStopHaltsASweepAtOnceAndDisarms) {
  const Guideline& g = handbook().get("kidney_right_flank");
  ReadyToSweep r(g, 13, temp_dir("estop"));
  PeerProcess& peer = r.peer;
  BridgeBackend& robot = r.robot;
  ToolBox& tools = r.tools;
  std::string fired;
  {
    EmergencyStop estop([&](const std::string& why) {
      fired = why;
      robot.emergency_stop(why);
    });
    size_t reached = 0;
    const MotionResult m = robot.follow(tools.state().trajectory, 20, 5, [&](size_t i) {
      reached = i + 1;
      if (reached == 2) {
        std::thread([&] { estop.trigger("operator key"); }).join();  // as the terminal watcher would
      }
    });
    EXPECT_FALSE(m.ok);
    EXPECT_EQ(reached, 2u);
  }
  EXPECT_EQ(fired, "operator key");
  EXPECT_FALSE(robot.armed());
  EXPECT_FALSE(robot.move_to(robot.pose(), 10).ok);  // refused here, never sent
  robot.disconnect();
  EXPECT_EQ(peer.wait(), 0);
  EXPECT_EQ(peer.count("stop"), 1);
  EXPECT_EQ(peer.count("waypoint"), 2);
  EXPECT_EQ(peer.count("follow_done"), 0);
}

TEST(Bridge, WireEncodingsRoundTripExactly) {
  UltrasoundFrame f;
  f.lines = 3;
  f.samples = 2;
  f.data = {0.1f, 0.25f, 1.0f / 3.0f, 0.0f, 1.0f, 0.7f};
  f.probe_pose.p = Vec3(0.1, -0.2, 1.0 / 7.0);
  f.probe_pose.R = Eigen::AngleAxisd(0.3, Vec3(1, 2, 3).normalized()).toRotationMatrix();
  f.id = 17;
  const UltrasoundFrame g = frame_from_json(json::parse(frame_to_json(f).dump()));
  EXPECT_EQ(g.data, f.data);
  EXPECT_EQ(g.probe_pose.R, f.probe_pose.R);
  EXPECT_EQ(g.probe_pose.p, f.probe_pose.p);
  EXPECT_EQ(g.id, 17);
  for (const std::string s : std::vector<std::string>{"", "a", "ab", "abc", "abcd", std::string("\0\xff\x10", 3)}) EXPECT_EQ(base64_decode(base64_encode(s)), s);
  EXPECT_THROW(frame_from_json({{"lines", 3}}), Error);
}

TEST(Deploy, ExpertRunOnTheSimulatorHasEvalsClosedLoopOutcomeOnHeldOutGuidelines) {
  const std::string dir = temp_dir("same_as_eval");
  ExpertPolicy expert;
  for (const Guideline* g : std::vector<const Guideline*>{handbook().split("heldout")[0], handbook().split("heldout")[3]}) {
    EvalOptions eo;
    eo.guidelines = {g->id};
    eo.step_seeds = 0;
    eo.success_seeds = 1;
    eo.first_seed = 800;
    const EvalRun er = evaluate_policy(handbook(), expert, eo);
    ASSERT_EQ(er.episodes.size(), 1u);
    DeployOptions d;
    d.query = g->queries.front();
    d.split = "heldout";
    d.seed = 1800;  // eval's closed loop: first_seed + 1000 + i
    d.voice = "off";
    d.out_dir = dir + "/" + g->id;
    std::istringstream in;
    std::ostringstream out;
    const DeployResult r = run_deployed(handbook(), expert, d, in, out);
    ASSERT_EQ(r.guideline->id, g->id);
    EXPECT_EQ(r.summary["success"], er.episodes[0].success) << g->id;
    EXPECT_EQ(r.summary["steps"], er.episodes[0].steps) << g->id;
    EXPECT_TRUE(file_exists(d.out_dir + "/report.md"));
  }
}
