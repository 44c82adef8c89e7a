// The agent loop (see episode.h).
#include "agent/episode.h"

#include <chrono>
#include <fstream>

#include "common/error.h"
#include "guidelines/workflow.h"

namespace russ::rt {

using nlohmann::json;

namespace {
double ms_since(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t).count();
}
}  // namespace

const char* episode_end_name(EpisodeEnd e) {
  switch (e) {
    case EpisodeEnd::Finished: return "finished";
    case EpisodeEnd::StepLimit: return "step_limit";
    case EpisodeEnd::SafetyAbort: return "safety_abort";
    case EpisodeEnd::Stopped: return "stopped";
  }
  return "?";
}

json StepRecord::to_json() const {
  return {{"step", step},
          {"response", response},
          {"parse", parse_status_name(parse)},
          {"call", call ? call->to_json() : json(nullptr)},
          {"valid", valid},
          {"result", result},
          {"observation", observation},
          {"timing_ms", {{"policy", policy_ms}, {"tool", tool_ms}}}};
}

json History::transcript() const {
  json t = json::array();
  for (const StepRecord& s : steps) t.push_back({{"response", s.response}, {"observation", s.observation}});
  return t;
}

Episode run_episode(Policy& policy, ToolBox& tools, const ToolCatalog& catalog, const Guideline& guideline,
                    const std::string& task, const EpisodeOptions& opt) {
  const auto t_start = std::chrono::steady_clock::now();
  Episode ep;
  ep.history.task = task;
  ep.history.guideline = &guideline;
  std::ofstream log;
  if (!opt.log_path.empty()) {
    log.open(opt.log_path);
    if (!log) fail("cannot write the episode log '" + opt.log_path + "'", "check that the directory exists");
  }
  auto stop_requested = [&] {
    if (!opt.stop_check) return false;
    ep.stop_reason = opt.stop_check();
    if (ep.stop_reason.empty()) return false;
    ep.end = EpisodeEnd::Stopped;
    return true;
  };
  const int max_steps = opt.max_steps > 0 ? opt.max_steps : worst_case_steps(guideline);
  for (int step = 0; step < max_steps; ++step) {
    if (stop_requested()) break;
    StepRecord rec;
    rec.step = step;
    const json prompt_history = log.is_open() || opt.on_step ? ep.history.transcript() : json::array();
    auto t0 = std::chrono::steady_clock::now();
    rec.response = policy.respond(ep.history);
    rec.policy_ms = ms_since(t0);
    const ParsedResponse parsed = parse_response(rec.response, &catalog);
    rec.parse = parsed.status;
    rec.call = parsed.call;
    bool terminal = false;
    if (!parsed.call) {
      rec.observation = "Your response could not be used: " + parsed.error + " Answer with <think>…</think><tool>{…}</tool>.";
    } else {
      t0 = std::chrono::steady_clock::now();
      ToolResult r;
      try {
        r = tools.run(*parsed.call);
      } catch (const DeviceLost& e) {
        r.tool = parsed.call->name;
        r.status = "failed";
        r.observation = std::string("A device was lost: ") + e.what() + ". The examination was stopped.";
        r.details["device_lost"] = e.what();
        ep.end = EpisodeEnd::Stopped;
        ep.stop_reason = e.what();
      }
      rec.tool_ms = ms_since(t0);
      rec.result = r.to_json();
      rec.observation = r.observation;
      rec.valid = parsed.valid() && r.status != "invalid";
      if (r.status == "ok")
        for (const auto& [k, v] : r.observes.items()) ep.history.vars[k] = v;
      if (r.terminal) {
        terminal = true;
        ep.finish_status = r.finish_status;
      }
    }
    if (log.is_open()) {
      json line = rec.to_json();
      line["history"] = prompt_history;
      log << line.dump() << "\n";
    }
    if (opt.on_step) opt.on_step(rec, prompt_history);
    ep.history.steps.push_back(std::move(rec));
    if (ep.end == EpisodeEnd::Stopped || (!terminal && stop_requested())) break;
    if (terminal) {
      ep.end = EpisodeEnd::Finished;
      break;
    }
    if (tools.safety_refusals() >= opt.max_safety_refusals) {
      ep.end = EpisodeEnd::SafetyAbort;
      break;
    }
  }
  ep.wall_ms = ms_since(t_start);
  return ep;
}

}  // namespace russ::rt
