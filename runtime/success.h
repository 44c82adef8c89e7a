// Success of a simulated examination, as the paper defines it: the target organ is visualised — an
// unshadowed, coupled cross-section of at least the organ's minimum area (sim/anatomy.h) in some frame of
// the final sweep, with at least 60 % of that cross-section unshadowed or at least 1.5× the minimum area
// unshadowed (bone: its surface only) — and every
// required step of the guideline was done (non-optional, non-terminal steps that are unconditional or whose
// condition holds on the final observations; done = a valid call with the step's tool and matching scored
// arguments), and the episode ended with finish(status success). Uses the simulator's ground truth.
#pragma once

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "runtime/episode.h"
#include "runtime/sim_backend.h"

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

SuccessReport evaluate_success(const Guideline& g, const Episode& ep, const ToolCatalog& catalog,
                               const SimBackend& sim, const ExamState& state);

}  // namespace russ::rt
