// Teacher judgement — compares a teacher LLM's response for one step with the expert's reference call and
// decides what goes into the dataset: accepted (valid, right tool, every scored argument ≈ reference, no
// extra keys), repaired (right call but a format problem, or argument spellings like 10.0 for 10 — the
// teacher's reasoning is kept and the call re-rendered from the reference), or rejected (wrong tool,
// wrong value, unparseable — the expert's response is used instead).
#pragma once

#include <string>

#include <nlohmann/json.hpp>

#include "reward/catalog.h"
#include "reward/tool_call.h"

namespace russ {

enum class TeacherVerdict { Accepted, Repaired, Rejected };
const char* teacher_verdict_name(TeacherVerdict v);

struct TeacherJudgement {
  TeacherVerdict verdict = TeacherVerdict::Rejected;
  std::string response;  // the text to store (empty when rejected: the caller uses the expert's)
  std::string reason;    // why repaired or rejected
};

TeacherJudgement judge_teacher_response(const std::string& teacher_text, const ToolCall& reference, const ToolCatalog& catalog);

struct TeacherStats {
  size_t requested = 0, accepted = 0, repaired = 0, rejected = 0, request_failures = 0;
  void add(TeacherVerdict v);
  nlohmann::json to_json() const;
};

}  // namespace russ
