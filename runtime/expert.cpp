// The guideline-following expert policy (see expert.h).
#include "runtime/expert.h"

#include <map>

#include "common/error.h"
#include "common/text.h"

namespace russ::rt {

namespace {

// Advances from `ptr` to the first step whose `when` holds, recording the decisions.
int first_applicable(const Guideline& g, int ptr, const std::map<std::string, nlohmann::json>& vars,
                     std::vector<BranchEvent>& ev) {
  while (ptr < int(g.steps.size())) {
    const GuidelineStep& s = g.steps[ptr];
    if (!s.when) return ptr;
    const bool holds = s.when->eval(vars);
    ev.push_back({s.id, "when", holds});
    if (holds) return ptr;
    ++ptr;
  }
  return ptr;
}

}  // namespace

ExpertDecision expert_decide(const Guideline& g, const History& h) {
  ExpertDecision d;
  std::map<std::string, nlohmann::json> vars;
  std::map<std::string, int> jumps;
  int ptr = 0;
  for (const StepRecord& rec : h.steps) {
    ptr = first_applicable(g, ptr, vars, d.branches);
    if (ptr >= int(g.steps.size())) fail("guideline '" + g.id + "' ran past its last step", "its last step must be unconditional and terminal");
    const GuidelineStep& s = g.steps[ptr];
    if (rec.result.is_object() && rec.result.value("status", "") == "ok")
      for (const auto& [k, v] : rec.result.at("observes").items()) vars[k] = v;
    if (rec.result.is_object() && rec.result.value("tool", "") == "finish") {
      d.step = -1;
      return d;
    }
    if (s.then) {
      const bool cond = !s.then->when || s.then->when->eval(vars);
      const bool take = cond && jumps[s.id] < s.then->max;
      d.branches.push_back({s.id, "then", take});
      if (take) {
        ++jumps[s.id];
        ptr = g.step_index(s.then->step);
        continue;
      }
    }
    ++ptr;
  }
  ptr = first_applicable(g, ptr, vars, d.branches);
  if (ptr >= int(g.steps.size())) fail("guideline '" + g.id + "' ran past its last step", "its last step must be unconditional and terminal");
  d.step = ptr;
  d.call = g.steps[ptr].call;
  return d;
}

std::string TemplateRationale::write(const Guideline& g, int step, const History& h) const {
  const GuidelineStep& s = g.steps[step];
  std::string first = s.text;
  const size_t dot = first.find(". ");
  if (dot != std::string::npos) first = first.substr(0, dot + 1);
  std::string why = "Guideline step " + std::to_string(step + 1) + " (" + s.id + "): " + first;
  if (!h.steps.empty()) why += " Last observation: " + h.steps.back().observation;
  // The protocol forbids tags inside the reasoning.
  for (const char* tag : {"<think>", "</think>", "<tool>", "</tool>"}) {
    size_t p;
    while ((p = why.find(tag)) != std::string::npos) why.erase(p, std::string(tag).size());
  }
  return text::squash_spaces(why);
}

std::string ExpertPolicy::respond(const History& h) {
  if (!h.guideline) fail("the expert policy needs the episode's guideline in the history");
  const ExpertDecision d = expert_decide(*h.guideline, h);
  if (d.step < 0) fail("the expert was asked for a step after the examination finished");
  return render_response(rationale_->write(*h.guideline, d.step, h), d.call);
}

}  // namespace russ::rt
