// Rationale writer — the <think> text of an expert step: what the last observation showed, which guideline
// step applies and why (conditions that held or failed, jumps back with their attempt count, exhausted
// retries), and why these arguments (the values the step states). Phrasing varies with a seeded RNG so the
// model learns the reasoning, not one sentence per tool. Deterministic for a given RNG state.
#pragma once

#include <random>
#include <string>

#include "guidelines/workflow.h"
#include "reward/catalog.h"
#include "reward/tool_call.h"
#include "agent/expert.h"

namespace russ {

struct RationaleInput {
  const Guideline* guideline = nullptr;
  StepDecision decision;           // how the workflow reached this step
  ToolCall call;                   // the call being made
  const ObservationVars* vars = nullptr;  // the latest observation variables
  std::string last_tool;           // "" at the first step
  // The call's tool in this catalog lists its arguments in its "required" order (the order a guideline step
  // states them in: start before end, tolerance before the largest shift), optional ones after; without a
  // catalog, alphabetically.
  const ToolCatalog* catalog = nullptr;
};

std::string write_rationale(const RationaleInput& in, std::mt19937& rng);

// "the patient moved", "contact is poor", "the kidney is not visible", "offset_mm is above 10", …
std::string describe_condition(const Condition& c, const ObservationVars& vars, bool holds, const std::string& organ);

// The expert's reasoning as the SFT traces carry it: write_rationale over a replay of the workflow, seeded per
// episode and step. The dataset builder writes traces with it, and evaluation's teacher-forced histories use
// it too, so a model is scored on histories that read like the ones it was trained on.
class WorkflowRationale : public rt::RationaleWriter {
 public:
  // `catalog` (kept by pointer, must outlive the writer) orders each call's arguments as RationaleInput says.
  explicit WorkflowRationale(uint64_t seed, const ToolCatalog* catalog = nullptr) : seed_(seed), catalog_(catalog) {}
  std::string write(const Guideline& g, int step, const rt::History& h) const override;

 private:
  uint64_t seed_;
  const ToolCatalog* catalog_;
};

}  // namespace russ
