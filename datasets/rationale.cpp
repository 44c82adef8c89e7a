// Implementation of the expert rationale writer.
#include "datasets/rationale.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <initializer_list>

#include "common/error.h"
#include "common/text.h"

namespace russ {

using nlohmann::json;

namespace {

template <size_t N>
const char* pick(const char* const (&options)[N], std::mt19937& rng) {
  return options[std::uniform_int_distribution<size_t>(0, N - 1)(rng)];
}
const char* pick(std::initializer_list<const char*> options, std::mt19937& rng) {
  return options.begin()[std::uniform_int_distribution<size_t>(0, options.size() - 1)(rng)];
}

std::string organ_name(const std::string& organ) {
  std::string o = organ;
  for (auto& c : o)
    if (c == '_') c = ' ';
  if (o == "ivc") return "IVC";
  return o;
}

std::string num(const json& v) { return v.is_number() ? text::fmt_num(v.get<double>()) : v.dump(); }

// One comparison in words; `truth` says whether the comparison holds right now.
std::string phrase(const Condition::Comparison& c, bool truth, const std::string& organ) {
  const bool positive = (c.op == "==") == truth;  // does the variable have the compared value?
  const json& v = c.value;
  const std::string o = "the " + organ_name(organ);
  if (v.is_boolean()) {
    const bool val = v.get<bool>() == positive;
    if (c.var == "patient_moved") return val ? "the patient moved during the sweep" : "the patient kept still";
    if (c.var == "breath_held") return val ? "the patient is holding the breath" : "the patient did not hold the breath";
    if (c.var == "organ_visible") return o + (val ? " is visible" : " is not visible");
    if (c.var == "organ_centered") return o + (val ? " is centred" : " is off-centre");
    if (c.var == "trajectory_refined") return val ? "the trajectory was refined" : "no refinement was needed";
    if (c.var == "contact_adjusted") return val ? "the contact had to be adjusted" : "no contact adjustment was needed";
    if (c.var == "shadowing") return val ? "acoustic shadowing hides part of " + o : "there is no shadowing";
    if (c.var == "force_limit_reached") return val ? "the force limit is reached" : "the force is still below its limit";
    if (c.var == "patient_compliant") return val ? "the patient followed the instruction" : "the patient did not follow the instruction";
    if (c.var == "planned") return val ? "a trajectory is planned" : "no trajectory is planned yet";
    std::string var = c.var;
    for (auto& ch : var)
      if (ch == '_') ch = ' ';
    return var + (val ? " is true" : " is false");
  }
  std::string var = c.var;
  for (auto& ch : var)
    if (ch == '_') ch = ' ';
  if (v.is_string()) {
    const std::string val = v.get<std::string>();
    if (c.var == "contact") return std::string("contact is ") + (positive ? "" : "not ") + val;
    if (c.var == "patient_position") {
      std::string p = val;
      for (auto& ch : p)
        if (ch == '_') ch = ' ';
      return std::string("the patient is ") + (positive ? "" : "not ") + p;
    }
    return var + (positive ? " is " : " is not ") + val;
  }
  if (c.op == "==" || c.op == "!=") return var + (positive ? " equals " : " differs from ") + num(v);
  const bool holds = truth;
  const char* cmp = c.op == "<" ? (holds ? "below" : "not below") : c.op == "<=" ? (holds ? "at most" : "above")
                  : c.op == ">" ? (holds ? "above" : "not above") : (holds ? "at least" : "below");
  return var + " is " + cmp + " " + num(v);
}

std::string sarg(const json& a, const char* key) {
  if (!a.contains(key) || !a[key].is_string()) return "?";
  std::string s = a[key].get<std::string>();
  return s;
}

// "k v, k v" in the catalog's own key names — the reasoning names every value it copies, and, being
// key-value shaped rather than handbook prose, never quotes guideline text. Keys in `order` come first, in that
// order; the rest follow alphabetically. A step states a tool's values in a natural order (from the start to the
// end landmark, the off-centre tolerance before the largest shift, the force step before the force ceiling), and
// the catalog's "required" list follows it, so listing the values in that order lets a model copy two values of
// one kind in the order the step gives them (docs/notes/issue-6.md, Session 9).
std::string key_values(const json& a, const std::vector<std::string>& order, const std::vector<std::string>& skip) {
  std::vector<std::string> keys;
  for (const auto& k : order)
    if (a.contains(k)) keys.push_back(k);
  for (auto it = a.begin(); it != a.end(); ++it)
    if (std::find(keys.begin(), keys.end(), it.key()) == keys.end()) keys.push_back(it.key());
  std::vector<std::string> kv;
  for (const auto& k : keys) {
    if (std::find(skip.begin(), skip.end(), k) != skip.end()) continue;
    const json& v = a[k];
    kv.push_back(k + " " + (v.is_string() ? v.get<std::string>() : num(v)));
  }
  return text::join(kv, ", ");
}

std::string action(const ToolCall& call, const ToolCatalog* catalog, std::mt19937& rng) {
  const json& a = call.arguments;
  std::string head;
  std::vector<std::string> skip;
  if (call.name == "execute_robot") {
    if (sarg(a, "target") == "pose")
      head = sarg(a, "purpose") == "rgbd_capture" ? pick({"RGB-D capture first", "the camera needs the overview", "capture pose"}, rng)
                                                  : pick({"robot to a named pose", "pose move", "repositioning move"}, rng);
    else
      head = pick({"scan sweep", "sweep the probe", "run the trajectory"}, rng);
  } else if (call.name == "plan_trajectory") {
    head = std::string(pick({"trajectory plan for the ", "plan the sweep over the ", "planner target "}, rng)) + organ_name(sarg(a, "organ"));
  } else if (call.name == "adjust_contact") {
    head = pick({"contact check on the confidence map", "confidence-map contact check", "contact evaluation"}, rng);
  } else if (call.name == "refine_trajectory") {
    head = std::string(pick({"segmentation and refinement of the ", "refine around the ", "localise the "}, rng)) + organ_name(sarg(a, "organ"));
  } else if (call.name == "voice_guidance") {
    head = pick({"patient instruction", "voice guidance", "spoken instruction"}, rng);
    skip.push_back("message");
  } else if (call.name == "finish") {
    head = sarg(a, "status") == "success" ? pick({"examination complete", "done, target shown", "finish as success"}, rng)
                                          : pick({"examination failed", "stop, target not shown", "finish as failed"}, rng);
    skip.push_back("summary");
  } else {
    head = std::string(pick({"call ", "use ", "next tool "}, rng)) + call.name;
  }
  const ToolSpec* spec = catalog ? catalog->find(call.name) : nullptr;
  const std::string kv = key_values(a, spec ? spec->parameters.required : std::vector<std::string>{}, skip);
  return head + " (" + call.name + (kv.empty() ? "" : ": " + kv) + ")";
}

}  // namespace

std::string describe_condition(const Condition& c, const ObservationVars& vars, bool holds, const std::string& organ) {
  const auto cmps = c.comparisons();
  std::vector<std::string> parts;
  for (const auto& cmp : cmps) {
    Condition single = Condition::parse(cmp.var + " " + cmp.op + " " + (cmp.value.is_string() ? cmp.value.get<std::string>() : cmp.value.dump()));
    const bool truth = single.eval(vars);
    // for a single comparison describe how it stands; for compound conditions describe each part as it stands
    parts.push_back(phrase(cmp, cmps.size() == 1 ? holds : truth, organ));
  }
  return text::join(parts, " and ");
}

std::string write_rationale(const RationaleInput& in, std::mt19937& rng) {
  const Guideline& g = *in.guideline;
  const ObservationVars empty;
  const ObservationVars& vars = in.vars ? *in.vars : empty;
  const StepDecision& d = in.decision;
  const int n = d.step + 1;
  std::vector<std::string> parts;

  if (in.last_tool.empty()) {
    parts.push_back(std::string(pick({"The guideline is \"", "Following \"", "Task guideline: \""}, rng)) + g.title + "\".");
  }
  if (d.jump_exhausted && d.jump_from >= 0) {
    parts.push_back("Step " + std::to_string(d.jump_from + 1) + " allows only " + std::to_string(d.jump_max) +
                    pick({" repeats, so I continue.", " retries and they are used up.", " attempts; no more repeats."}, rng));
  }
  if (d.via_jump && d.jump_from >= 0) {
    const GuidelineStep& from = g.steps[static_cast<size_t>(d.jump_from)];
    std::string why = from.then && from.then->when ? describe_condition(*from.then->when, vars, true, g.organ) : "";
    std::string s = why.empty() ? std::string("Step ") + std::to_string(d.jump_from + 1) + " says to go back"
                                : std::string(pick({"Since ", "Because ", "As "}, rng)) + why + ", step " +
                                      std::to_string(d.jump_from + 1) + " sends me back";
    s += " to step " + std::to_string(n) + " (repeat " + std::to_string(d.jump_count) + " of " + std::to_string(d.jump_max) + ").";
    parts.push_back(s);
  }
  for (int k : d.skipped) {
    const GuidelineStep& s = g.steps[static_cast<size_t>(k)];
    if (!s.when) continue;
    parts.push_back("Step " + std::to_string(k + 1) + pick({" does not apply: ", " is skipped because ", " is not needed since "}, rng) +
                    describe_condition(*s.when, vars, false, g.organ) + ".");
  }
  const GuidelineStep& step = g.steps[static_cast<size_t>(d.step)];
  if (step.when) {
    parts.push_back(std::string(pick({"Step ", "Now step ", "Next, step "}, rng)) + std::to_string(n) +
                    pick({" applies because ", " is needed since ", " applies: "}, rng) +
                    describe_condition(*step.when, vars, true, g.organ) + ".");
  } else if (!d.via_jump) {
    parts.push_back(std::string(pick({"Next is step ", "Now step ", "The guideline continues with step "}, rng)) +
                    std::to_string(n) + ".");
  }
  std::string act = action(in.call, in.catalog, rng);
  if (!act.empty()) act[0] = static_cast<char>(std::toupper(static_cast<unsigned char>(act[0])));
  parts.push_back(act + pick({", as the step states.", ".", ", using the values in the guideline."}, rng));
  return text::join(parts, " ");
}

namespace {

// Replays the guideline workflow over a history and returns the decision for the next step.
StepDecision replay(const Guideline& g, const rt::History& h, ObservationVars& vars) {
  GuidelineWorkflow wf(g);
  vars.clear();
  StepDecision d = wf.start(vars);
  for (const rt::StepRecord& rec : h.steps) {
    if (rec.result.is_object() && rec.result.value("status", "") == "ok" && rec.result.contains("observes"))
      for (const auto& [k, v] : rec.result["observes"].items()) vars[k] = v;
    d = wf.advance(vars);
  }
  return d;
}

}  // namespace

std::string WorkflowRationale::write(const Guideline& g, int step, const rt::History& h) const {
  ObservationVars vars;
  const StepDecision d = replay(g, h, vars);
  if (d.step != step)
    fail("workflow replay disagrees with the expert on guideline '" + g.id + "' (step " + std::to_string(step + 1) + " vs " +
         std::to_string(d.step + 1) + ")", "the two implementations of the annotation semantics must agree; this is a bug");
  std::mt19937 rng(static_cast<uint32_t>(seed_ * 1000003u + h.steps.size() * 7919u + 11u));
  const std::string last = h.steps.empty() || !h.steps.back().call ? "" : h.steps.back().call->name;
  return write_rationale({&g, d, g.steps[static_cast<size_t>(step)].call, &vars, last, catalog_}, rng);
}

}  // namespace russ
