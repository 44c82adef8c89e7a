// Implementation of the teacher judgement.
#include "datasets/teacher.h"

#include "reward/dense_reward.h"
#include "reward/protocol.h"

namespace russ {

const char* teacher_verdict_name(TeacherVerdict v) {
  switch (v) {
    case TeacherVerdict::Accepted: return "accepted";
    case TeacherVerdict::Repaired: return "repaired";
    case TeacherVerdict::Rejected: return "rejected";
  }
  return "rejected";
}

TeacherJudgement judge_teacher_response(const std::string& text, const ToolCall& reference, const ToolCatalog& catalog) {
  TeacherJudgement j;
  const ParsedResponse p = parse_response(text, &catalog);
  if (!p.call) {
    j.reason = std::string(parse_status_name(p.status)) + ": " + p.error;
    return j;
  }
  if (p.call->name != reference.name) {
    j.reason = "wrong tool: " + p.call->name + " instead of " + reference.name;
    return j;
  }
  const DenseArgumentReward reward(catalog);
  const RewardBreakdown b = reward.score_call(reference, *p.call);
  for (const auto& kv : b.key_correct) {
    if (!kv.second) {
      j.reason = "wrong value for '" + kv.first + "'";
      return j;
    }
  }
  const bool exact_keys = *b.s_extra == 0.0 && p.call->arguments.size() == reference.arguments.size();
  if (p.valid() && exact_keys && !p.think.empty() && *p.call == reference) {
    j.verdict = TeacherVerdict::Accepted;
    j.response = text;
    return j;
  }
  if (p.think.empty()) {
    j.reason = "no reasoning to keep";
    return j;
  }
  std::string think = p.think;
  for (const char* tag : {kThinkOpen, kThinkClose, kToolOpen, kToolClose}) {
    size_t pos;
    while ((pos = think.find(tag)) != std::string::npos) think.erase(pos, std::string(tag).size());
  }
  j.verdict = TeacherVerdict::Repaired;
  j.response = render_response(think, reference);
  j.reason = !p.valid() ? std::string(parse_status_name(p.status)) + ": " + p.error
                        : (!exact_keys ? "argument keys differ from the reference" : "argument spelling differs from the reference");
  return j;
}

void TeacherStats::add(TeacherVerdict v) {
  if (v == TeacherVerdict::Accepted) ++accepted;
  else if (v == TeacherVerdict::Repaired) ++repaired;
  else ++rejected;
}

nlohmann::json TeacherStats::to_json() const {
  return {{"requested", requested}, {"accepted", accepted}, {"repaired", repaired}, {"rejected", rejected},
          {"request_failures", request_failures}};
}

}  // namespace russ
