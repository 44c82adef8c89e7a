// Success of a simulated examination, as the paper defines it: the target organ is visualised — an
// unshadowed, coupled cross-section of at least the organ's minimum area (sim/anatomy.h) in some frame of
// the final sweep, with at least 60 % of that cross-section unshadowed or at least 1.5× the minimum area
// unshadowed (bone: its surface only) — and every
// required step of the guideline was done, and the episode ended with finish(status success). Required steps
// are judged by walking the guideline's workflow along the episode (success.cpp missing_required_steps): a
// conditional step is required when its condition holds at the moment the workflow reaches it, not on the
// final observations; a step is done by a valid call with its tool and matching scored arguments, one call per
// visit (each round of a `then` loop needs its own calls). Uses the simulator's ground truth.
#pragma once

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "agent/episode.h"
#include "agent/sim_backend.h"

namespace russ::rt {

struct SuccessReport {
  bool success = false;
  bool visualized = false;
  bool required_done = false;
  bool finished = false;
  double best_visible_mm2 = 0;
  double best_fraction = 0;
  double best_section_mm2 = 0;       // largest in-plane cross-section, shadowed or not
  std::vector<std::string> missing_steps;
  std::string failure;               // "" on success, else the first reason
  nlohmann::json to_json() const;
};

// The required steps of `g` the episode left undone, in walk order ([] = every required step done): the
// guideline's workflow walked along the episode's calls and observations (see the file comment).
std::vector<std::string> missing_required_steps(const Guideline& g, const Episode& ep, const ToolCatalog& catalog);

SuccessReport evaluate_success(const Guideline& g, const Episode& ep, const ToolCatalog& catalog,
                               const SimBackend& sim, const ExamState& state);

}  // namespace russ::rt
