// One deployed examination, as `russ run` performs it with any policy (the bundle's model in production,
// the expert or a scripted policy in tests): retrieve the guideline for the query (BM25), then on the
// simulator run exactly eval's closed loop (run_sim_scan, same seed → same outcome as `russ eval`), or on
// the bridge connect to the robot, arm it (START or --arm), and run the agent loop with the emergency stop
// watching; every event goes to the audit log, and report.md / summary.json are written at the end.
#pragma once

#include <cstdint>
#include <iosfwd>
#include <string>

#include <nlohmann/json.hpp>

#include "guidelines/handbook.h"
#include "runtime/bridge.h"
#include "runtime/ros_backend.h"
#include "agent/episode.h"

namespace russ::rt {

struct DeployOptions {
  std::string query;              // the request; "" with a guideline id = the guideline's first example query
  std::string guideline;          // force this guideline id instead of retrieval
  std::string split = "all";      // guidelines retrieval may return: all | train | heldout
  uint64_t seed = 91000;          // simulator seed (eval's closed loop uses first_seed + 1000 + i)
  std::string backend = "sim";    // sim | bridge | ros
  BridgeOptions bridge;
  RosOptions ros;                 // backend ros: master, topics, frames, timing (configs/ros.json)
  bool bag = true;                // backend ros: record examination.bag in out_dir unless ros.bag_path names one
  bool arm = false;               // --arm: scripted arming (logged); otherwise the operator types START
  bool estop_signals = true;      // SIGINT/SIGTERM trigger the emergency stop (bridge)
  bool estop_terminal = true;     // "s"/"stop" on stdin triggers it (bridge)
  std::string voice = "auto";     // auto | espeak | print | off
  std::string out_dir;            // audit.jsonl, episode.jsonl, report.md, summary.json (+ sweep images on sim)
  int max_steps = 40;
  nlohmann::json bundle = nlohmann::json::object();  // manifest facts for the report header
};

struct DeployResult {
  const Guideline* guideline = nullptr;
  Episode episode;
  nlohmann::json summary;  // {guideline, seed, backend, success (sim), steps, end, finish_status, failure, ...}
};

// `in`/`out`: the operator's terminal (arming prompt, progress, voice text).
DeployResult run_deployed(const Handbook& hb, Policy& policy, const DeployOptions& opt, std::istream& in, std::ostream& out);

// The guideline a query retrieves from a split (throws when nothing matches).
const Guideline& retrieve_guideline(const Handbook& hb, const std::string& query, const std::string& split, std::ostream* log = nullptr);

}  // namespace russ::rt
