// Audit trail of a deployed examination: audit.jsonl gets one JSON line per event as it happens (start,
// arming, each step with its prompt-visible history, <think> text, call, safety verdict, tool status,
// observation and timing, stops, end) and report.md is the readable per-episode report a clinician can
// inspect afterwards (what was asked, which guideline, every step in a table, the reasoning, the outcome).
#pragma once

#include <fstream>
#include <functional>
#include <mutex>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "agent/episode.h"

namespace russ::rt {

// The safety verdict of a step as the audit records it: "ok" (motion passed the supervisor or no motion),
// "refused" (the supervisor refused: reason), "not_armed", "stopped" (e-stop or lost robot), "no_call".
struct StepSafety {
  std::string verdict;
  std::string reason;
};
StepSafety step_safety(const StepRecord& s);

class AuditLog {
 public:
  explicit AuditLog(const std::string& path);  // "" = keep in memory only
  void event(const std::string& kind, nlohmann::json fields = nlohmann::json::object());
  void step(const StepRecord& s, const nlohmann::json& history);
  const std::vector<nlohmann::json>& events() const { return events_; }
  // Also hands every event line to `sink` (the ROS backend publishes and bags them); nullptr: none.
  void set_sink(std::function<void(const nlohmann::json&)> sink);

 private:
  std::mutex mu_;
  std::ofstream out_;
  std::vector<nlohmann::json> events_;
  std::function<void(const nlohmann::json&)> sink_;
};

// report.md: `header` {bundle, model, template, guideline, title, task, seed, backend, armed_by, ...} and
// `outcome` {end, finish_status, success, failure, stop_reason, ...} around the episode's steps.
std::string episode_report_markdown(const nlohmann::json& header, const Episode& ep, const nlohmann::json& outcome);

// "1234" / "12.5": milliseconds for reports and consoles.
std::string fmt_ms(double ms);

// p50/p95/max of the policy time (prompt → validated call) over the steps, in ms.
nlohmann::json step_latency_ms(const Episode& ep);

}  // namespace russ::rt
