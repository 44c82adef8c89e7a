// Guideline — one scanning procedure of the handbook: what the agent sees (title, numbered natural-language
// steps) and, per step, the machine-checkable annotation it never sees (expected call, when the step
// applies, where to go next). File format: guidelines/handbook/README.md.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "common/error.h"
#include "common/source_map.h"
#include "guidelines/condition.h"
#include "reward/catalog.h"
#include "reward/tool_call.h"

namespace russ {

// After a step ran: jump back (or forward) to `step` while `when` holds, at most `max` times per episode.
struct StepGoto {
  std::string step;
  std::optional<Condition> when;  // absent: always
  int max = 1;
};

struct GuidelineStep {
  std::string id;
  std::string text;                // what the model reads
  ToolCall call;                   // the expected tool and arguments
  std::optional<Condition> when;   // the step applies only if this holds on the latest observations
  std::optional<StepGoto> then;    // control flow after the step
  bool optional = false;           // not required for success
  bool terminal = false;           // its tool ends the episode (catalog "terminal", e.g. finish)
  int line = 0;                    // line in the file, for messages
};

struct Guideline {
  std::string id;
  std::string split;               // "train" | "heldout"
  std::string title;
  std::string organ;
  std::string side;
  std::string patient_position;    // expected initial position
  std::vector<std::string> queries;   // example user requests (retrieval is measured on them)
  std::vector<std::string> keywords;  // extra index terms for retrieval (synonyms, abbreviations)
  std::vector<GuidelineStep> steps;
  std::string notes;               // free text for humans
  std::string file;

  // Index of the step with this id, or -1.
  int step_index(const std::string& step_id) const;
  // The guideline as the model sees it: title and numbered step texts, no annotations.
  std::string render() const;
  // Every model-visible text separately (title, each step, each query), for overlap checks: phrases
  // never span two segments.
  std::vector<std::string> visible_segments() const;
};

struct Diagnostic {
  Location where;
  std::string message;
  std::string str() const { return where.str() + ": " + message; }
};

// Parses and checks one guideline document against the catalog. Every problem is appended to `diags`;
// returns the guideline when it could be built (it may still have diagnostics).
std::optional<Guideline> parse_guideline(const Document& doc, const ToolCatalog& catalog, std::vector<Diagnostic>& diags);

}  // namespace russ
