// Audit log and per-episode report (see audit.h).
#include "runtime/audit.h"

#include <chrono>
#include <ctime>
#include <sstream>

#include "common/error.h"
#include "common/files.h"
#include "common/json_util.h"
#include "common/text.h"
#include "eval/metrics.h"
#include "reward/protocol.h"

namespace russ::rt {

using nlohmann::json;

namespace {

std::string utc_now_ms() {
  const auto now = std::chrono::system_clock::now();
  const std::time_t t = std::chrono::system_clock::to_time_t(now);
  const long ms = long(std::chrono::duration_cast<std::chrono::milliseconds>(now.time_since_epoch()).count() % 1000);
  char buf[40];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%S", std::gmtime(&t));
  char out[48];
  std::snprintf(out, sizeof out, "%s.%03ldZ", buf, ms);
  return out;
}

// Markdown table cell: one line, pipes escaped, shortened.
std::string cell(std::string s, size_t max = 160) {
  for (char& c : s)
    if (c == '\n' || c == '\r') c = ' ';
  std::string out;
  for (char c : s) out += c == '|' ? std::string("\\|") : std::string(1, c);
  if (out.size() > max) out = out.substr(0, max) + "…";
  return out;
}

}  // namespace

std::string fmt_ms(double ms) {
  char buf[32];
  std::snprintf(buf, sizeof buf, ms >= 100 ? "%.0f" : "%.1f", ms);
  return buf;
}

StepSafety step_safety(const StepRecord& s) {
  if (!s.call) return {"no_call", ""};
  const std::string status = s.result.is_object() ? s.result.value("status", "") : "";
  if (s.result.is_object() && s.result.contains("details") && s.result["details"].contains("device_lost"))
    return {"stopped", s.result["details"]["device_lost"].get<std::string>()};
  if (status == "refused") {
    if (text::starts_with(s.observation, "Safety supervisor refused")) return {"refused", s.observation};
    if (s.observation.find("not armed") != std::string::npos) return {"not_armed", s.observation};
    return {"stopped", s.observation};
  }
  return {"ok", ""};
}

AuditLog::AuditLog(const std::string& path) {
  if (!path.empty()) {
    make_dirs(std::filesystem::path(path).parent_path().string());
    out_.open(path);
    if (!out_) fail(Location{path}, "cannot write the audit log");
  }
}

void AuditLog::event(const std::string& kind, json fields) {
  std::lock_guard<std::mutex> lock(mu_);
  json line = {{"event", kind}, {"time_utc", utc_now_ms()}};
  for (auto& [k, v] : fields.items()) line[k] = v;
  if (out_.is_open()) {
    out_ << line.dump() << "\n";
    out_.flush();
  }
  if (sink_) sink_(line);
  events_.push_back(std::move(line));
}

void AuditLog::set_sink(std::function<void(const json&)> sink) {
  std::lock_guard<std::mutex> lock(mu_);
  sink_ = std::move(sink);
}

void AuditLog::step(const StepRecord& s, const json& history) {
  const ParsedResponse p = parse_response(s.response);
  const StepSafety safety = step_safety(s);
  event("step", {{"step", s.step},
                 {"history", history},
                 {"response", s.response},
                 {"think", p.think},
                 {"parse", parse_status_name(s.parse)},
                 {"call", s.call ? s.call->to_json() : json(nullptr)},
                 {"valid", s.valid},
                 {"safety", {{"verdict", safety.verdict}, {"reason", safety.reason}}},
                 {"tool_status", s.result.is_object() ? s.result.value("status", "") : ""},
                 {"result", s.result},
                 {"observation", s.observation},
                 {"timing_ms", {{"policy", s.policy_ms}, {"tool", s.tool_ms}}}});
}

json step_latency_ms(const Episode& ep) {
  std::vector<double> v;
  for (const StepRecord& s : ep.history.steps) v.push_back(s.policy_ms);
  if (v.empty()) return {{"steps", 0}};
  return {{"steps", v.size()}, {"p50", quantile(v, 0.5)}, {"p95", quantile(v, 0.95)}, {"max", quantile(v, 1.0)}};
}

std::string episode_report_markdown(const json& header, const Episode& ep, const json& outcome) {
  std::ostringstream md;
  auto str = [](const json& j, const char* k) {
    if (!j.contains(k) || j[k].is_null()) return std::string("—");
    return j[k].is_string() ? j[k].get<std::string>() : j[k].dump();
  };
  md << "# Examination report — " << str(header, "title") << "\n\n";
  md << "| | |\n|---|---|\n";
  for (const auto& [k, v] : header.items()) md << "| " << k << " | " << cell(v.is_string() ? v.get<std::string>() : v.dump(), 400) << " |\n";
  md << "\n## Outcome\n\n| | |\n|---|---|\n";
  for (const auto& [k, v] : outcome.items()) md << "| " << k << " | " << cell(v.is_string() ? v.get<std::string>() : v.dump(), 400) << " |\n";
  const json lat = step_latency_ms(ep);
  if (lat.value("steps", 0) > 0)
    md << "| step latency (prompt → call) | p50 " << fmt_ms(lat["p50"].get<double>()) << " ms, p95 "
       << fmt_ms(lat["p95"].get<double>()) << " ms |\n";
  md << "\n## Steps\n\n| # | tool | arguments | safety | status | observation | model ms | tool ms |\n"
        "|---|---|---|---|---|---|---|---|\n";
  for (const StepRecord& s : ep.history.steps) {
    const StepSafety safety = step_safety(s);
    md << "| " << s.step + 1 << " | " << (s.call ? s.call->name : "(unparsed: " + std::string(parse_status_name(s.parse)) + ")")
       << " | " << cell(s.call ? json_compact(s.call->arguments) : "", 200) << " | " << safety.verdict << " | "
       << (s.result.is_object() ? s.result.value("status", "") : "") << " | " << cell(s.observation, 240) << " | "
       << fmt_ms(s.policy_ms) << " | " << fmt_ms(s.tool_ms) << " |\n";
  }
  md << "\n## Reasoning per step\n\n";
  for (const StepRecord& s : ep.history.steps) {
    const ParsedResponse p = parse_response(s.response);
    md << "**Step " << s.step + 1 << "** — " << (s.call ? s.call->name : "no call") << "\n\n> "
       << cell(p.think.empty() ? "(no reasoning given)" : p.think, 2000) << "\n\n";
    const StepSafety safety = step_safety(s);
    if (safety.verdict != "ok" && safety.verdict != "no_call") md << "Safety: **" << safety.verdict << "** — " << cell(safety.reason, 600) << "\n\n";
  }
  return md.str();
}

}  // namespace russ::rt
