// Implementation of the expert rationale writer.
#include "datasets/rationale.h"

#include <cmath>
#include <cstdio>
#include <initializer_list>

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

std::string arg(const json& a, const char* key) { return a.contains(key) ? num(a[key]) : "?"; }
std::string sarg(const json& a, const char* key) {
  if (!a.contains(key) || !a[key].is_string()) return "?";
  std::string s = a[key].get<std::string>();
  return s;
}

std::string action(const ToolCall& call, std::mt19937& rng) {
  const json& a = call.arguments;
  if (call.name == "execute_robot") {
    if (sarg(a, "target") == "pose") {
      static const char* const v[] = {"I move the robot to the %s pose at %s mm/s", "the robot goes to the %s pose at %s mm/s",
                                      "I send the arm to %s at %s mm/s"};
      char buf[256];
      std::snprintf(buf, sizeof buf, pick(v, rng), sarg(a, "pose").c_str(), arg(a, "speed_mm_s").c_str());
      std::string s = buf;
      if (sarg(a, "purpose") == "rgbd_capture") s += pick({" to capture the RGB-D views", " for the RGB-D capture", " so the camera sees the body"}, rng);
      return s;
    }
    static const char* const v[] = {"I sweep along the trajectory at %s mm/s with %s N", "I run the scan at %s mm/s under %s N of contact force",
                                    "the probe follows the planned path at %s mm/s pressing with %s N"};
    char buf[256];
    std::snprintf(buf, sizeof buf, pick(v, rng), arg(a, "speed_mm_s").c_str(), arg(a, "force_n").c_str());
    return buf;
  }
  if (call.name == "plan_trajectory") {
    static const char* const v[] = {"I plan a %s %s sweep of the %s from %s to %s", "the plan is a %s %s path over the %s, %s to %s",
                                    "I let the planner build a %s %s trajectory for the %s from %s to %s"};
    char buf[512];
    std::snprintf(buf, sizeof buf, pick(v, rng), sarg(a, "probe_orientation").c_str(), sarg(a, "side").c_str(),
                  organ_name(sarg(a, "organ")).c_str(), sarg(a, "start").c_str(), sarg(a, "end").c_str());
    return buf;
  }
  if (call.name == "adjust_contact") {
    static const char* const v[] = {"I check the contact against a mean confidence of %s, with %s N steps up to %s N",
                                    "the confidence map must reach %s; each correction adds %s N, capped at %s N",
                                    "I evaluate contact with threshold %s, force step %s N and limit %s N"};
    char buf[256];
    std::snprintf(buf, sizeof buf, pick(v, rng), arg(a, "min_confidence").c_str(), arg(a, "force_step_n").c_str(), arg(a, "max_force_n").c_str());
    return buf;
  }
  if (call.name == "refine_trajectory") {
    static const char* const v[] = {"I segment the %s and refine if it is more than %s mm off-centre, shifting at most %s mm",
                                    "refinement checks the %s against a %s mm tolerance with a %s mm shift limit",
                                    "I localise the %s in the sweep (tolerance %s mm, max shift %s mm)"};
    char buf[256];
    std::snprintf(buf, sizeof buf, pick(v, rng), organ_name(sarg(a, "organ")).c_str(), arg(a, "tolerance_mm").c_str(), arg(a, "max_shift_mm").c_str());
    return buf;
  }
  if (call.name == "voice_guidance") {
    std::string instr = sarg(a, "instruction");
    std::string words = instr;
    for (auto& c : words)
      if (c == '_') c = ' ';
    std::string s = std::string(pick({"I tell the patient: ", "I ask the patient to ", "voice guidance: "}, rng));
    s += words + " (" + instr + ")";
    if (a.contains("duration_s")) s += " for " + arg(a, "duration_s") + " s";
    return s;
  }
  if (call.name == "finish") {
    const std::string st = sarg(a, "status");
    return st == "success" ? pick({"I finish with status success", "the examination is complete: success",
                                                        "I end the scan as a success"}, rng)
                           : pick({"I finish with status failed", "the examination ends as failed",
                                                        "I stop and report failure"}, rng);
  }
  std::vector<std::string> kv;
  for (auto it = a.begin(); it != a.end(); ++it)
    kv.push_back(it.key() + " " + (it.value().is_string() ? it.value().get<std::string>() : num(it.value())));
  return std::string(pick({"I call ", "the call is ", "I use "}, rng)) + call.name + (kv.empty() ? "" : " with " + text::join(kv, ", "));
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
  std::string act = action(in.call, rng);
  if (!act.empty()) act[0] = static_cast<char>(std::toupper(static_cast<unsigned char>(act[0])));
  parts.push_back(act + pick({", as the step states.", ".", ", using the values in the guideline."}, rng));
  return text::join(parts, " ");
}

}  // namespace russ
