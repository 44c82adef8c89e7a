// ExpertPolicy — follows the guideline's annotations against the observations exactly as
// guidelines/handbook/README.md specifies, by walking guidelines/workflow.h (GuidelineWorkflow, the one
// implementation of the annotation semantics). It is stateless: every decision replays the history from
// the first step, so it also gives the reference call for any history the expert itself produced (teacher
// forcing for datasets and evaluation). Any other history is replayed best-effort: once it runs past the
// guideline's terminal step the decision says `off_guideline` instead of failing. The `<think>` text
// comes from a separate, pluggable RationaleWriter.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "agent/episode.h"

namespace russ::rt {

class RationaleWriter {
 public:
  virtual ~RationaleWriter() = default;
  // Reasoning for emitting `step` (index into the guideline) given the history so far.
  virtual std::string write(const Guideline& g, int step, const History& h) const = 0;
};

// Short template rationale: the step's purpose and the observation it reacts to.
class TemplateRationale : public RationaleWriter {
 public:
  std::string write(const Guideline& g, int step, const History& h) const override;
};

// One decision the annotations made: a step's `when` (applies / skipped) or its `then` (jump / next).
struct BranchEvent {
  std::string step;
  std::string kind;     // "when" | "then"
  bool taken = false;   // when: the step applied; then: the jump was taken
  std::string key() const { return step + "." + kind + "." + (taken ? (kind == "when" ? "applies" : "jump") : (kind == "when" ? "skipped" : "next")); }
};

struct ExpertDecision {
  int step = -1;                      // guideline step to emit next (-1: the episode ended or went off the guideline)
  ToolCall call;
  std::vector<BranchEvent> branches;  // every decision made while replaying the history
  bool off_guideline = false;         // the history went on past the guideline's terminal step
};

// Replays the annotations over `h` (each history step is taken as the execution of the step the expert
// would have emitted) and returns the next step. Never throws for any history.
ExpertDecision expert_decide(const Guideline& g, const History& h);

class ExpertPolicy : public Policy {
 public:
  explicit ExpertPolicy(std::shared_ptr<const RationaleWriter> rationale = std::make_shared<TemplateRationale>())
      : rationale_(std::move(rationale)) {}
  std::string name() const override { return "expert"; }
  std::string respond(const History& h) override;

 private:
  std::shared_ptr<const RationaleWriter> rationale_;
};

}  // namespace russ::rt
