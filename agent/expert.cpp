// The guideline-following expert policy (see expert.h).
#include "agent/expert.h"

#include "common/error.h"
#include "common/text.h"
#include "guidelines/workflow.h"

namespace russ::rt {

namespace {

// The branch events of one workflow decision: the `then` of the step left (`from`), the `when`s passed
// over, and the `when` of the step arrived at.
void record(const Guideline& g, int from, const StepDecision& sd, std::vector<BranchEvent>& ev) {
  if (from >= 0 && g.steps[size_t(from)].then) ev.push_back({g.steps[size_t(from)].id, "then", sd.via_jump});
  for (int i : sd.skipped) ev.push_back({g.steps[size_t(i)].id, "when", false});
  if (sd.step >= 0 && g.steps[size_t(sd.step)].when) ev.push_back({g.steps[size_t(sd.step)].id, "when", true});
}

}  // namespace

ExpertDecision expert_decide(const Guideline& g, const History& h) {
  ExpertDecision d;
  GuidelineWorkflow wf(g);
  ObservationVars vars;
  record(g, -1, wf.start(vars), d.branches);
  for (const StepRecord& rec : h.steps) {
    if (wf.finished()) {  // the history goes on past the terminal step: no step of the guideline left
      d.off_guideline = true;
      return d;
    }
    if (rec.result.is_object() && rec.result.value("status", "") == "ok" && rec.result.contains("observes") &&
        rec.result.at("observes").is_object())
      for (const auto& [k, v] : rec.result.at("observes").items()) vars[k] = v;
    if (rec.result.is_object() && rec.result.value("tool", "") == "finish") return d;  // d.step = -1: ended
    const int from = wf.current();
    record(g, from, wf.advance(vars), d.branches);
  }
  if (wf.finished()) {
    d.off_guideline = true;
    return d;
  }
  d.step = wf.current();
  d.call = g.steps[size_t(d.step)].call;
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
  if (d.off_guideline)  // someone else's history ran past the guideline's end: close the examination
    return render_response("The history went past the guideline's last step; nothing of it is left to do.",
                           ToolCall{"finish", {{"status", "failed"}, {"summary", "The examination went off the guideline."}}});
  if (d.step < 0) fail("the expert was asked for a step after the examination finished");
  return render_response(rationale_->write(*h.guideline, d.step, h), d.call);
}

}  // namespace russ::rt
