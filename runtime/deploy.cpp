// One deployed examination on the simulator, the bridge or ROS (see deploy.h).
#include "runtime/deploy.h"

#include <ostream>

#include "common/error.h"
#include "common/files.h"
#include "common/json_util.h"
#include "common/text.h"
#include "guidelines/retrieval.h"
#include "runtime/audit.h"
#include "runtime/operator.h"
#include "agent/scan.h"
#include "agent/sim_backend.h"

namespace russ::rt {

using nlohmann::json;

const Guideline& retrieve_guideline(const Handbook& hb, const std::string& query, const std::string& split, std::ostream* log) {
  const GuidelineRetriever retriever(hb.split(split));
  const std::vector<RetrievalHit> hits = retriever.search(query, 3);
  if (hits.empty()) fail("no guideline matches the query '" + query + "'", "name the organ and side, e.g. \"scan the right kidney\"");
  if (log) {
    *log << "Retrieved (BM25):";
    for (const RetrievalHit& h : hits) *log << "  " << h.guideline->id << " " << text::fmt_num(h.score, 4);
    *log << "\n";
  }
  return *hits.front().guideline;
}

DeployResult run_deployed(const Handbook& hb, Policy& policy, const DeployOptions& opt, std::istream& in, std::ostream& out) {
  if (opt.backend != "sim" && opt.backend != "bridge" && opt.backend != "ros") fail("--backend must be sim, bridge or ros, not '" + opt.backend + "'");
  if (opt.query.empty() && opt.guideline.empty()) fail("nothing to do", "pass --query \"scan the right kidney\" (or --guideline ID)");
  DeployResult res;
  const Guideline& g = opt.guideline.empty() ? retrieve_guideline(hb, opt.query, opt.split, &out) : hb.get(opt.guideline);
  res.guideline = &g;
  const std::string task = !opt.query.empty() ? opt.query : g.queries.empty() ? g.title : g.queries.front();
  const std::string out_dir = opt.out_dir;
  if (!out_dir.empty()) make_dirs(out_dir);
  AuditLog audit(out_dir.empty() ? "" : out_dir + "/audit.jsonl");
  Voice voice(opt.voice, out);
  json header = {{"title", g.title}, {"guideline", g.id}, {"task", task}, {"policy", policy.name()},
                 {"backend", opt.backend}, {"seed", opt.seed}};
  for (const char* k : {"bundle", "model", "chat_template", "russ_version"})
    if (opt.bundle.contains(k)) header[k] = opt.bundle[k];
  audit.event("start", header);
  out << "Guideline: " << g.id << " — " << g.title << "\nTask: " << task << "\n";

  EpisodeOptions eo;
  eo.max_steps = opt.max_steps;
  eo.on_step = [&](const StepRecord& s, const json& history) {
    audit.step(s, history);
    const StepSafety safety = step_safety(s);
    out << "[step " << s.step + 1 << "] " << (s.call ? s.call->name + " " + json_compact(s.call->arguments) : "(no call)")
        << "  (" << fmt_ms(s.policy_ms) << " ms)\n        " << (safety.verdict == "ok" ? "" : "[" + safety.verdict + "] ")
        << s.observation << "\n";
    if (s.call && s.call->name == "voice_guidance" && s.call->arguments.contains("message") &&
        s.call->arguments["message"].is_string() && s.result.is_object() && s.result.value("status", "") == "ok")
      voice.say(s.call->arguments["message"].get<std::string>());
  };

  json outcome;
  std::unique_ptr<RosBackend> ros_robot;  // outlives the "end" event, which goes to its bag too
  struct SinkReset {
    AuditLog& audit;
    ~SinkReset() { audit.set_sink(nullptr); }
  } sink_reset{audit};
  if (opt.backend == "sim") {
    // Exactly eval's closed loop (eval/evaluate.cpp): run_sim_scan, and a scan error is a failed episode.
    try {
      ScanOutcome so = run_sim_scan(hb, g, opt.seed, &policy, out_dir, eo, task);
      res.episode = std::move(so.episode);
      res.summary = so.summary;
    } catch (const DeviceLost&) {
      throw;
    } catch (const Error& err) {
      res.summary = {{"guideline", g.id}, {"seed", opt.seed}, {"success", false}, {"failure", std::string("scan error: ") + err.what()}};
    }
    outcome = {{"success", res.summary.value("success", false)}, {"failure", res.summary.value("failure", json(nullptr))}};
  } else {
    // A real robot (or the simulated one behind the bridge / ROS): arming, e-stop, the agent loop.
    auto on_robot = [&](auto& robot, const std::string& where, const std::string& lost_text) {
      audit.event("connected", {{"robot", robot.robot_info()}, {"at", where}});
      out << "Connected to " << robot.robot_info().value("robot", std::string("robot")) << " at " << where << "\n";
      const ArmingDecision arming = ask_to_arm(opt.arm, in, out);
      audit.event("arming", {{"armed", arming.armed}, {"by", arming.by}, {"answer", arming.answer}});
      header["armed_by"] = arming.armed ? arming.by : "not armed";
      if (arming.armed) robot.arm();
      EmergencyStop estop([&](const std::string& why) {
        robot.emergency_stop(why);
        audit.event("emergency_stop", {{"reason", why}});
        out << "\nEMERGENCY STOP (" << why << "): motion halted.\n" << std::flush;
      });
      if (opt.estop_signals) estop.install_signal_handlers();
      if (opt.estop_terminal) estop.watch_terminal(0);
      eo.log_path = out_dir.empty() ? "" : out_dir + "/episode.jsonl";
      eo.stop_check = [&]() -> std::string {
        if (estop.triggered()) return "emergency stop (" + estop.reason() + ")";
        if (robot.lost()) return lost_text;
        if (robot.stopped()) return "emergency stop (" + robot.stop_reason() + ")";
        return "";
      };
      if (arming.armed) out << "Armed. Emergency stop: Ctrl-C, or type s + Enter.\n";
      ToolBox tools(hb.catalog, robot.devices(), population_atlas(), g.patient_position);
      if (arming.armed) {
        res.episode = run_episode(policy, tools, hb.catalog, g, task, eo);
      } else {  // no examination without arming: nothing is asked of the policy and nothing moves
        res.episode.history.task = task;
        res.episode.history.guideline = &g;
        res.episode.end = EpisodeEnd::Stopped;
        res.episode.stop_reason = "the robot was not armed";
      }
      json tool_names = json::array();
      for (const StepRecord& s : res.episode.history.steps) tool_names.push_back(s.call ? s.call->name : "<unparsed>");
      res.summary = {{"guideline", g.id}, {"seed", opt.seed}, {"policy", policy.name()}, {"steps", res.episode.history.steps.size()},
                     {"tools", tool_names}, {"end", episode_end_name(res.episode.end)}, {"finish_status", res.episode.finish_status},
                     {"wall_ms", res.episode.wall_ms}, {"motion_commands", robot.motion_commands_sent()}};
      outcome = {{"success", nullptr}, {"note", "no ground truth on a real robot: the clinician judges the images"}};
    };
    if (opt.backend == "bridge") {
      BridgeBackend robot(opt.bridge);
      on_robot(robot, opt.bridge.host + ":" + std::to_string(opt.bridge.port), "robot bridge connection lost");
    } else {
      RosOptions ro = opt.ros;
      if (ro.bag_path.empty() && opt.bag && !out_dir.empty()) ro.bag_path = out_dir + "/examination.bag";
      ros_robot = std::make_unique<RosBackend>(ro);
      // Every audit event (steps with their reasoning and call included, the end too) also goes to ROS and the
      // bag; the ones logged before the robot was connected first.
      for (const json& e : audit.events()) ros_robot->publish_event(e);
      RosBackend* robot = ros_robot.get();
      audit.set_sink([robot](const json& e) { robot->publish_event(e); });
      on_robot(*robot, "ROS master " + robot->robot_info().value("master", std::string()), "ROS robot lost");
      if (!ro.bag_path.empty()) res.summary["bag"] = ro.bag_path;
    }
  }
  res.summary["backend"] = opt.backend;
  res.summary["task"] = task;
  res.summary["step_latency_ms"] = step_latency_ms(res.episode);
  outcome["end"] = episode_end_name(res.episode.end);
  outcome["finish_status"] = res.episode.finish_status;
  outcome["steps"] = res.episode.history.steps.size();
  if (!res.episode.stop_reason.empty()) outcome["stop_reason"] = res.episode.stop_reason;
  res.summary["end"] = outcome["end"];
  if (!res.episode.stop_reason.empty()) res.summary["stop_reason"] = res.episode.stop_reason;
  audit.event("end", {{"summary", res.summary}});
  if (!out_dir.empty()) {
    write_file_atomic(out_dir + "/summary.json", res.summary.dump(2) + "\n");
    write_file_atomic(out_dir + "/report.md", episode_report_markdown(header, res.episode, outcome));
  }
  out << "End: " << outcome["end"].get<std::string>()
      << (res.episode.finish_status.empty() ? "" : " (finish: " + res.episode.finish_status + ")")
      << (opt.backend == "sim" ? std::string(", success: ") + (res.summary.value("success", false) ? "yes" : "no") : "") << "\n";
  return res;
}

}  // namespace russ::rt
