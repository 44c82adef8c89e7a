// Augmentation of training guidelines. Values: a copy of a guideline whose numeric call arguments (speeds,
// forces, thresholds, tolerances, durations) are redrawn, in the step text and the annotation together, so
// that traces teach the model to copy values from the guideline it reads instead of memorising the ten
// training guidelines' numbers (docs/notes/issue-6.md, Session 3). Held-out guidelines are never touched.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "guidelines/guideline.h"

namespace russ {

struct AugmentConfig {
  double fraction = 0.0;  // share of episodes (per guideline and seed, deterministic) on a redrawn copy
  double spread = 0.3;    // a value v is redrawn uniformly in [v(1-spread), v(1+spread)], rounded like v
  bool names = false;     // also relabel the organ and landmark names of those episodes (relabel_names)
  double structure = 0.0;  // share of those episodes whose guideline is also restructured (augment_structure)
};

struct ValueChange {
  std::string step, key;  // step id and argument name
  double from = 0, to = 0;
};

// True when (guideline, seed) is one of the `fraction` of episodes that get a redrawn copy.
bool augment_episode(const AugmentConfig& cfg, const std::string& guideline_id, uint64_t seed);

// A copy of `g` with every numeric argument whose value its step text states exactly once (and no other
// argument of the step shares) redrawn with the given spread, deterministically from `seed`. The new value
// keeps the original's decimals, differs from it, stays inside the catalog's minimum/maximum and the safety
// limits the supervisor enforces (contact speed <= 45 mm/s, forces <= 24 N), and replaces the number in the
// step text and in the call's string arguments (a spoken message that says "10 seconds"). `changes` lists them.
Guideline augment_values(const Guideline& g, const ToolCatalog& catalog, uint64_t seed, double spread,
                         std::vector<ValueChange>* changes = nullptr);

// True when an augmented (guideline, seed) also gets a restructured guideline (a `structure` share of them).
bool restructure_episode(const AugmentConfig& cfg, const std::string& guideline_id, uint64_t seed);

// A copy of `g` with another workflow: some of its steps that no jump leads to and that are not the capture,
// plan, sweep or a terminal step dropped (each with probability 0.3), and some step kinds it lacks borrowed from
// the `donors` (other training guidelines; each kind with probability 0.3: arm, reassure, relax, still,
// contact, refine, shadow, reposition, breath with its release), their organ renamed to g's in text, call and
// message, placed where that kind sits in an examination. A borrowed step is refused when its text names
// another side than g's, when it jumps to a step g lacks, when its text no longer states its call's values, when
// it contradicts a step g keeps (relax vs breath hold), and a reposition never enters a prone examination.
// At least one change is made when any is possible. The steps g must follow then stand at other numbers and in
// other combinations than in the ten training guidelines, so a model cannot recite a guideline's workflow from
// its wording: it has to read the numbered steps (docs/notes/issue-6.md, Session 8). `changes` lists what changed.
Guideline augment_structure(const Guideline& g, const std::vector<const Guideline*>& donors, const ToolCatalog& catalog,
                            uint64_t seed, std::vector<std::string>* changes = nullptr);

struct NameChange {
  std::string from, to;  // catalog enum values, e.g. "kidney" → "stomach"
};

// Relabels a recorded episode's organ and landmark names (the enum values its plan_trajectory and
// refine_trajectory calls use) with other names of the same catalog enums, injectively, in every text the
// model reads or writes: guideline, query, responses, calls, observations — both as the enum value
// ("right_12th_rib_tip") and in words ("right 12th rib tip"). The examination itself ran with the original
// names; only its text is relabelled, so the model must copy names from the guideline (the held-out
// guidelines name organs and landmarks the ten training guidelines never use).
struct TraceEpisode;
void relabel_names(TraceEpisode& ep, const ToolCatalog& catalog, uint64_t seed, std::vector<NameChange>* changes = nullptr);

}  // namespace russ
