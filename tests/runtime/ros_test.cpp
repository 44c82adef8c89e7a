// The ROS backend end to end against a real roscore on loopback and the simulated robot node (`russ sim
// robot-node`, a separate process): expert examinations over ROS are the simulator's own episodes (calls,
// observations, steps, finish) on train and held-out guidelines; stale state, an e-stop from the lab's topic
// and the robot node dying mid-sweep each halt the arm with no pose command published afterwards (checked by a
// subscriber here); the examination's rosbag passes `rosbag info` and plays back; the config is strict.
// One process for all of it (roscpp allows one ros::init per process): CTest runs the binary as one test.
#include <gtest/gtest.h>

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <sstream>
#include <thread>

#include <geometry_msgs/PoseStamped.h>
#include <ros/callback_queue.h>
#include <std_msgs/Bool.h>

#include "agent/expert.h"
#include "agent/scan.h"
#include "agent/sim_backend.h"
#include "agent/safety.h"
#include "agent/tools.h"
#include "common/error.h"
#include "common/files.h"
#include "common/text.h"
#include "guidelines/handbook.h"
#include "runtime/deploy.h"
#include "runtime/ros_backend.h"
#include "runtime/ros_msgs.h"
#include "tests/support/handbook.h"
#ifdef RUSS_ROS_TEST_MODEL
#include "model/runtime.h"
#include "runtime/bundle.h"
#include "runtime/bundle_model.h"
#endif

using namespace russ;
using namespace russ::rt;
using nlohmann::json;

namespace {

const Handbook& handbook() { return russ::testing::default_handbook(); }

std::string temp_dir(const std::string& name) {
  const auto p = std::filesystem::temp_directory_path() / ("russ_ros_test_" + name + "_" + std::to_string(::getpid()));
  std::filesystem::remove_all(p);
  std::filesystem::create_directories(p);
  return p.string();
}

pid_t spawn(const std::vector<std::string>& argv, const std::string& stdout_path) {
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::setpgid(0, 0);
    FILE* f = std::fopen(stdout_path.c_str(), "w");
    if (f) {
      ::dup2(::fileno(f), 1);
      ::dup2(::fileno(f), 2);
    }
    std::vector<char*> a;
    for (const std::string& s : argv) a.push_back(const_cast<char*>(s.c_str()));
    a.push_back(nullptr);
    ::execvp(a[0], a.data());
    ::_exit(127);
  }
  return pid;
}

void stop_group(pid_t& pid, int sig) {
  if (pid <= 0) return;
  ::kill(-pid, sig);
  for (int i = 0; i < 100; ++i) {
    if (::waitpid(pid, nullptr, WNOHANG) == pid) {
      pid = -1;
      return;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  ::kill(-pid, SIGKILL);
  ::waitpid(pid, nullptr, 0);
  pid = -1;
}

std::string master_uri;

// roscore on a free loopback port for the whole binary.
class RosCore : public ::testing::Environment {
 public:
  void SetUp() override {
    const std::string dir = temp_dir("roscore");
    ::setenv("ROS_HOME", dir.c_str(), 1);
    ::setenv("ROS_LOG_DIR", dir.c_str(), 1);
    ::setenv("ROS_IP", "127.0.0.1", 1);
    const int port = 20000 + int(::getpid() % 20000);
    master_uri = "http://127.0.0.1:" + std::to_string(port) + "/";
    ::setenv("ROS_MASTER_URI", master_uri.c_str(), 1);
    pid_ = spawn({"roscore", "-p", std::to_string(port)}, dir + "/roscore.log");
    ros_msgs::init_ros(master_uri, "russ_ros_test", true, false, 30);
  }
  void TearDown() override {
    ros::shutdown();
    stop_group(pid_, SIGINT);
  }

 private:
  pid_t pid_ = -1;
};

const auto* const kRosCore = ::testing::AddGlobalTestEnvironment(new RosCore);

// `russ sim robot-node` for one guideline and seed; stopped (if still running) on destruction.
struct RobotNode {
  pid_t pid = -1;
  std::string log;
  RobotNode(const Guideline& g, uint64_t seed, const std::string& dir, const std::vector<std::string>& extra = {}) {
    log = dir + "/node.jsonl";
    std::vector<std::string> argv = {RUSS_BINARY, "sim", "robot-node", "--guideline", g.id, "--seed", std::to_string(seed), "--log", log};
    argv.insert(argv.end(), extra.begin(), extra.end());
    pid = spawn(argv, dir + "/node.out");
  }
  ~RobotNode() { stop_group(pid, SIGTERM); }
  int wait_exit(double timeout_s) {
    const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    int status = 0;
    while (std::chrono::steady_clock::now() < until) {
      if (::waitpid(pid, &status, WNOHANG) == pid) {
        pid = -1;
        return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    return -2;
  }
  long count(const std::string& event) const {
    long n = 0;
    if (!std::filesystem::exists(log)) return 0;
    for (const auto& l : text::split(read_file(log), '\n'))
      if (!text::trim(l).empty()) n += json::parse(l).value("event", "") == event;
    return n;
  }
};

RosOptions options() {
  RosOptions o;
  o.master_uri = master_uri;
  o.connect_timeout_s = 30;
  o.reply_timeout_s = 20;
  return o;
}

// Counts the pose commands on the command topic, as any node on the master sees them.
struct PoseCommandWatcher {
  ros::CallbackQueue queue;
  ros::NodeHandle nh;
  ros::Subscriber sub;
  std::unique_ptr<ros::AsyncSpinner> spinner;
  std::atomic<long> count{0};
  PoseCommandWatcher() {
    nh.setCallbackQueue(&queue);
    sub = nh.subscribe<geometry_msgs::PoseStamped>(RosTopics().command_pose, 100, [this](const geometry_msgs::PoseStampedConstPtr&) { ++count; });
    spinner = std::make_unique<ros::AsyncSpinner>(1, &queue);
    spinner->start();
  }
  ~PoseCommandWatcher() { spinner->stop(); }
};

DeployOptions ros_run(const Guideline& g, uint64_t seed, const std::string& out_dir) {
  DeployOptions o;
  o.guideline = g.id;
  o.seed = seed;
  o.backend = "ros";
  o.ros = options();
  o.arm = true;
  o.estop_signals = false;
  o.estop_terminal = false;
  o.voice = "off";
  o.out_dir = out_dir;
  o.max_steps = 0;  // the guideline's worst-case length, as run_sim_scan's default
  return o;
}

std::vector<std::string> observations(const Episode& ep) {
  std::vector<std::string> v;
  for (const StepRecord& s : ep.history.steps) v.push_back(s.observation);
  return v;
}
std::vector<std::string> calls(const Episode& ep) {
  std::vector<std::string> v;
  for (const StepRecord& s : ep.history.steps) v.push_back(s.call ? s.call->name + " " + s.call->arguments.dump() : "<none>");
  return v;
}

// 6 train and 5 held-out (guideline, seed) pairs.
std::vector<std::pair<std::string, uint64_t>> expert_pairs() {
  std::vector<std::pair<std::string, uint64_t>> all = {{"kidney_right_flank", 4242}, {"kidney_right_flank", 7}, {"liver_right_lobe", 11},
                                                        {"gallbladder_subcostal", 3}, {"spleen_intercostal", 5}, {"bladder_suprapubic", 21}};
  uint64_t next_seed = 90001;
  for (const Guideline* g : handbook().split("heldout"))
    if (all.size() < 11) all.push_back({g->id, next_seed++});
  return all;
}

// A robot node, a watcher of its pose commands, an armed backend and a ToolBox that has run the expert's steps
// up to (not including) the first sweep: the trajectory is planned and ready.
struct ReadyToSweep {
  RobotNode node;
  PoseCommandWatcher watch;
  RosBackend robot;
  ToolBox tools;
  ReadyToSweep(const Guideline& g, uint64_t seed, const std::string& dir, const std::vector<std::string>& faults, const RosOptions& o = options())
      : node(g, seed, dir, faults), robot(o), tools(handbook().catalog, robot.devices(), population_atlas(), g.patient_position) {
    robot.arm();
    SimBackend sim(seed, g.patient_position, g.organ, g.side);
    ToolBox direct(handbook().catalog, sim.devices(), population_atlas(), g.patient_position);
    ExpertPolicy expert;
    EpisodeOptions eo;
    eo.max_steps = 8;
    const Episode ep = run_episode(expert, direct, handbook().catalog, g, g.queries.front(), eo);
    for (const StepRecord& s : ep.history.steps) {
      if (s.call->name == "execute_robot" && s.call->arguments.value("target", "") == "trajectory") break;
      EXPECT_EQ(tools.run(*s.call).status, "ok") << s.call->name;
    }
  }
  const Trajectory& trajectory() { return tools.state().trajectory; }
};

}  // namespace

TEST(Ros, ExpertExaminationsOverRosAreTheSimulatorsOwnEpisodes) {
  // Train and held-out guidelines, several seeds: the same world through the topics, call for call.
  const std::vector<std::pair<std::string, uint64_t>> all = expert_pairs();
  int compared = 0;
  for (const auto& [id, seed] : all) {
    const Guideline& g = handbook().get(id);
    SCOPED_TRACE(id + " seed " + std::to_string(seed));
    const ScanOutcome direct = run_sim_scan(handbook(), g, seed);
    const std::string dir = temp_dir("match_" + id + "_" + std::to_string(seed));
    RobotNode node(g, seed, dir);
    const DeployOptions o = ros_run(g, seed, dir + "/run");
    std::istringstream in;
    std::ostringstream out;
    ExpertPolicy expert;
    const DeployResult res = run_deployed(handbook(), expert, o, in, out);
    EXPECT_EQ(episode_end_name(res.episode.end), episode_end_name(direct.episode.end)) << out.str();
    EXPECT_EQ(res.episode.finish_status, direct.episode.finish_status);
    EXPECT_EQ(calls(res.episode), calls(direct.episode));
    EXPECT_EQ(observations(res.episode), observations(direct.episode));
    EXPECT_EQ(res.episode.history.steps.size(), direct.episode.history.steps.size());
    EXPECT_TRUE(std::filesystem::exists(dir + "/run/examination.bag")) << "no bag written";
    ++compared;
  }
  EXPECT_GE(compared, 10) << "fewer than 10 guideline × seed pairs compared";
}

TEST(Ros, StaleRobotStateHaltsTheSweepAndNothingMovesUntilTheNextCommand) {
  // The state stops for 0.8 s after the third waypoint (> stale_s 0.2, < lost_s 2): russ sends nothing more,
  // waits for the state, and the sweep fails as halted; the robot is not lost and takes the next command.
  const Guideline& g = handbook().get("kidney_right_flank");
  const std::string dir = temp_dir("stale");
  ReadyToSweep r(g, 7, dir, {"--stale-after-waypoints", "3", "--stale-for-s", "0.8"});
  RosBackend& robot = r.robot;
  const PoseCommandWatcher& watch = r.watch;
  const RobotNode& node = r.node;
  const Trajectory traj = r.trajectory();
  ASSERT_GT(traj.waypoints.size(), 8u);
  size_t reached = 0;
  const long before = watch.count;
  const auto t0 = std::chrono::steady_clock::now();
  const MotionResult res = robot.follow(traj, 20, 5, [&](size_t i) {
    reached = i + 1;
    robot.acquire();
    std::this_thread::sleep_for(std::chrono::milliseconds(60));  // a sweep takes time on a real arm
  });
  const double took = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_FALSE(res.ok);
  EXPECT_NE(res.message.find("stale"), std::string::npos) << res.message;
  EXPECT_GE(reached, 3u);
  EXPECT_LT(reached, traj.waypoints.size());
  EXPECT_FALSE(robot.lost());
  EXPECT_GT(took, 0.5) << "the sweep did not wait for the state to come back";
  EXPECT_EQ(watch.count - before, long(node.count("waypoint"))) << "the robot executed what was published, no more";
  EXPECT_LE(node.count("waypoint"), long(reached) + 1);
  const long sent = watch.count;
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  EXPECT_EQ(watch.count, sent) << "a pose command was published after the halt";
  EXPECT_TRUE(robot.move_to(robot.pose(), 10).ok) << "the robot should take the next command once its state is back";
}

TEST(Ros, StateThatNeverComesBackIsALostRobot) {
  const Guideline& g = handbook().get("kidney_right_flank");
  const std::string dir = temp_dir("stale_lost");
  RosOptions o = options();
  o.lost_s = 1.0;
  ReadyToSweep r(g, 7, dir, {"--stale-after-waypoints", "2"}, o);
  RosBackend& robot = r.robot;
  const PoseCommandWatcher& watch = r.watch;
  const Trajectory traj = r.trajectory();
  EXPECT_THROW(robot.follow(traj, 20, 5, [&](size_t) { std::this_thread::sleep_for(std::chrono::milliseconds(60)); }), DeviceLost);
  EXPECT_TRUE(robot.lost());
  const long sent = watch.count;
  EXPECT_THROW(robot.move_to(robot.pose(), 10), DeviceLost);
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  EXPECT_EQ(watch.count, sent) << "a pose command was published to a lost robot";
}

TEST(Ros, AnEstopOnTheLabsTopicHaltsAtOnceAndForGood) {
  const Guideline& g = handbook().get("kidney_right_flank");
  const std::string dir = temp_dir("estop");
  ReadyToSweep r(g, 7, dir, {});
  RosBackend& robot = r.robot;
  const PoseCommandWatcher& watch = r.watch;
  const RobotNode& node = r.node;
  const Trajectory traj = r.trajectory();
  ASSERT_GT(traj.waypoints.size(), 5u);
  ros::NodeHandle nh;
  ros::Publisher button = nh.advertise<std_msgs::Bool>(RosTopics().estop, 1, true);  // the lab's e-stop node
  long sent_at_stop = -1;
  const MotionResult res = robot.follow(traj, 20, 5, [&](size_t i) {
    if (i != 2) return;
    std_msgs::Bool b;
    b.data = true;
    button.publish(b);
    for (int k = 0; k < 200 && !robot.stopped(); ++k) std::this_thread::sleep_for(std::chrono::milliseconds(5));
    sent_at_stop = watch.count;
  });
  EXPECT_FALSE(res.ok);
  EXPECT_TRUE(robot.stopped());
  EXPECT_NE(res.message.find("emergency stop"), std::string::npos) << res.message;
  EXPECT_FALSE(robot.move_to(robot.pose(), 10).ok);
  std::this_thread::sleep_for(std::chrono::milliseconds(400));
  EXPECT_EQ(watch.count, sent_at_stop) << "a pose command was published after the e-stop";
  EXPECT_EQ(node.count("waypoint"), 3);
  EXPECT_EQ(node.count("estop"), 1);
  button.shutdown();
}

TEST(Ros, TheRobotNodeDyingMidSweepEndsTheExaminationAsStoppedWithNothingMovingAfterwards) {
  const Guideline& g = handbook().get("kidney_right_flank");
  const std::string dir = temp_dir("lost");
  RobotNode node(g, 4242, dir, {"--exit-after-waypoints", "4"});
  PoseCommandWatcher watch;
  std::istringstream in;
  std::ostringstream out;
  ExpertPolicy expert;
  DeployOptions o = ros_run(g, 4242, dir + "/run");
  o.max_steps = 40;
  o.ros.lost_s = 1.0;
  const DeployResult res = run_deployed(handbook(), expert, o, in, out);
  EXPECT_EQ(res.episode.end, EpisodeEnd::Stopped) << out.str();
  EXPECT_NE(res.episode.stop_reason.find("lost"), std::string::npos) << res.episode.stop_reason;
  EXPECT_EQ(node.wait_exit(5), 3);
  const long sent = watch.count;
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  EXPECT_EQ(watch.count, sent) << "a pose command was published after the robot node died";
  EXPECT_EQ(node.count("waypoint"), 4);
}

TEST(Ros, TheExaminationBagPassesRosbagInfoAndPlaysBack) {
  const Guideline& g = handbook().get("kidney_right_flank");
  const std::string dir = temp_dir("bag");
  {
    RobotNode node(g, 4242, dir);
    std::istringstream in;
    std::ostringstream out;
    ExpertPolicy expert;
    DeployOptions o = ros_run(g, 4242, dir + "/run");
    o.max_steps = 40;
    const DeployResult res = run_deployed(handbook(), expert, o, in, out);
    ASSERT_EQ(res.episode.end, EpisodeEnd::Finished) << out.str();
    EXPECT_EQ(res.summary.value("bag", ""), dir + "/run/examination.bag");
  }
  const std::string bag = dir + "/run/examination.bag";
  ASSERT_TRUE(std::filesystem::exists(bag));
  EXPECT_FALSE(std::filesystem::exists(bag + ".active"));
  const std::string info = dir + "/info.txt";
  ASSERT_EQ(std::system(("rosbag info " + bag + " > " + info + " 2>&1").c_str()), 0) << read_file(info);
  const std::string text = read_file(info);
  for (const char* topic : {"/iiwa/state/CartesianPose", "/iiwa/state/CartesianWrench", "/iiwa/command/CartesianPose", "/ultrasound/image",
                            "/camera/depth/points", "/russ/agent/steps", "/russ/audit", "/russ/markers", "/russ/sweep"})
    EXPECT_NE(text.find(topic), std::string::npos) << topic << " missing from rosbag info:\n" << text;
  EXPECT_NE(text.find("sensor_msgs/Image"), std::string::npos);
  const std::string play = dir + "/play.txt";
  EXPECT_EQ(std::system(("ROS_MASTER_URI=" + master_uri + " rosbag play --immediate --quiet " + bag + " > " + play + " 2>&1").c_str()), 0)
      << read_file(play);
}

TEST(Ros, AnUnsafeCommandIsNeverPublishedAndNothingMovesUnarmed) {
  const Guideline& g = handbook().get("kidney_right_flank");
  ReadyToSweep r(g, 9, temp_dir("unsafe"), {});
  const long before = r.watch.count;
  const long sent_before = r.robot.motion_commands_sent();
  // Schema-valid but unsafe: 30 N exceeds the 25 N hard stop, 100 mm/s the 50 mm/s contact speed.
  const ToolResult force = r.tools.run({"execute_robot", {{"target", "trajectory"}, {"purpose", "scan"}, {"speed_mm_s", 20}, {"force_n", 30}}});
  const ToolResult speed = r.tools.run({"execute_robot", {{"target", "trajectory"}, {"purpose", "scan"}, {"speed_mm_s", 100}, {"force_n", 5}}});
  EXPECT_EQ(force.status, "refused");
  EXPECT_EQ(speed.status, "refused");
  SafeArm safe(r.robot, r.tools.supervisor());
  Pose far = r.robot.pose();
  far.p.z() = 2.5;
  EXPECT_FALSE(safe.move_to(far, 50).ok);
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  EXPECT_EQ(r.robot.motion_commands_sent(), sent_before);
  EXPECT_EQ(r.watch.count, before) << "an unsafe command reached the command topic";
  EXPECT_EQ(r.node.count("sweep"), 0);

  // A second backend that was never armed: the ToolBox's motion is refused here, nothing published.
  RosBackend unarmed(options());
  EXPECT_FALSE(unarmed.move_to(unarmed.pose(), 10).ok);
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  EXPECT_EQ(r.watch.count, before);
}

TEST(Ros, NoRobotOnTheMasterIsDeviceLostNamingWhatIsMissing) {
  RosOptions o = options();
  o.connect_timeout_s = 1;
  try {
    RosBackend robot(o);
    FAIL() << "connected to nothing";
  } catch (const DeviceLost& e) {
    EXPECT_NE(std::string(e.what()).find("/iiwa/state/CartesianPose"), std::string::npos) << e.what();
  }
}

TEST(RosConfig, UnknownKeysBadTopicsAndTimingAreRefusedWithTheirPointer) {
  const std::string dir = temp_dir("config");
  auto refused = [&](const std::string& body, const std::string& needle) {
    const std::string p = dir + "/ros.json";
    write_file_atomic(p, body);
    try {
      load_ros_options(p);
      ADD_FAILURE() << "accepted: " << body;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
  };
  refused(R"({"stale_ms": 1})", "stale_ms");
  refused(R"({"topics": {"state_pose": "iiwa/state"}})", "/topics/state_pose");
  refused(R"({"topics": {"estop": "/russ/e stop"}})", "/topics/estop");
  refused(R"({"stale_s": 0})", "/stale_s");
  refused(R"({"stale_s": 0.5, "lost_s": 0.2})", "/lost_s");
  refused(R"({"camera_in_tool": {"R": [[1,0,0],[0,1,0],[0,0,2]]}})", "/camera_in_tool/R");
  refused(R"({"master_uri": "127.0.0.1:11311"})", "/master_uri");
  const std::string p = dir + "/ok.json";
  write_file_atomic(p, R"({"topics": {"state_pose": "/robot/pose"}, "stale_s": 0.1})");
  const RosOptions o = load_ros_options(p);
  EXPECT_EQ(o.topics.state_pose, "/robot/pose");
  EXPECT_EQ(o.topics.state_wrench, RosTopics().state_wrench);
  EXPECT_DOUBLE_EQ(o.stale_s, 0.1);
  EXPECT_EQ(load_ros_options(std::string(RUSS_SOURCE_DIR) + "/configs/ros.json").topics.command_pose, RosTopics().command_pose);
}

#ifdef RUSS_ROS_TEST_MODEL
// The model path over ROS: a model bundle drives examinations over ROS and in process; greedy decoding on the same
// histories gives the same calls, so the episodes must be identical step for step. By default the embedded base
// model (models/base, trained by russ, exported as a bundle here) on a train and a held-out guideline; with
// RUSS_ROS_TEST_BUNDLE=DIR a given bundle (a tuned one) on the 11 pairs of the expert test.
TEST(Ros, AModelBundleDrivesTheSameEpisodesOverRosAsOnTheSimulator) {
  model::configure_runtime();
  const std::string dir = temp_dir("model");
  std::string bundle_dir;
  std::vector<std::pair<std::string, uint64_t>> pairs = {{"kidney_right_flank", 4242}, {"fast_ruq", 90003}};
  int max_steps = 6;
  if (const char* given = std::getenv("RUSS_ROS_TEST_BUNDLE")) {
    bundle_dir = given;
    pairs = expert_pairs();
    max_steps = 0;
  } else {
    const std::string run = dir + "/run";
    std::filesystem::create_directories(run);
    std::filesystem::copy(std::string(RUSS_SOURCE_DIR) + "/models/base", run + "/model", std::filesystem::copy_options::recursive);
    write_file_atomic(run + "/config.json", json{{"chat_template", {{"form", "compact"}, {"max_history_turns", 0}}}}.dump());
    ExportOptions ex;
    ex.run_dir = run;
    ex.out_dir = dir + "/bundle";
    ex.handbook_dir = RUSS_DEFAULT_HANDBOOK;
    export_bundle(ex);
    bundle_dir = ex.out_dir;
  }
  const Bundle bundle = open_bundle(bundle_dir);
  auto policy = bundle_policy(bundle, handbook().catalog, true, 200);
  long motions = 0;
  for (const auto& [id, seed] : pairs) {
    SCOPED_TRACE(id + " seed " + std::to_string(seed));
    const Guideline& g = handbook().get(id);
    EpisodeOptions eo;
    eo.max_steps = max_steps;
    const ScanOutcome direct = run_sim_scan(handbook(), g, seed, policy.get(), "", eo, g.queries.front());
    RobotNode node(g, seed, dir + "/" + id);
    DeployOptions o = ros_run(g, seed, dir + "/" + id + "/run");
    o.max_steps = max_steps;
    std::istringstream in;
    std::ostringstream out;
    const DeployResult res = run_deployed(handbook(), *policy, o, in, out);
    EXPECT_EQ(calls(res.episode), calls(direct.episode)) << out.str();
    EXPECT_EQ(observations(res.episode), observations(direct.episode));
    EXPECT_EQ(res.episode.finish_status, direct.episode.finish_status);
    motions += res.summary.value("motion_commands", 0L);
    std::printf("%s seed %llu: %zu steps, %ld motion commands, finish %s, sim success %s\n", id.c_str(),
                static_cast<unsigned long long>(seed), res.episode.history.steps.size(), res.summary.value("motion_commands", 0L),
                res.episode.finish_status.c_str(), direct.summary.value("success", false) ? "yes" : "no");
  }
  std::printf("motion commands over ROS in all: %ld\n", motions);
}
#endif
