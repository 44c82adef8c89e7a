// ToolBox — the five robot tools of the catalog plus finish, as real algorithms over the device
// interfaces: execute_robot (named poses, RGB-D capture of three views, sweeps recording a frame per
// waypoint), plan_trajectory (planner.h), adjust_contact (confidence_map.h: contact quality, tilt
// correction toward the confident side, force step), voice_guidance (patient channel), refine_trajectory
// (segmentation.h: organ found in the sweep, localised in 3D, path shifted and re-projected when
// off-centre). Every call is validated against the catalog first; an invalid, refused or impossible call
// returns an observation instead of throwing. Each result sets exactly the tool's catalog `observes`.
#pragma once

#include <algorithm>
#include <cmath>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "reward/catalog.h"
#include "reward/tool_call.h"
#include "agent/interfaces.h"
#include "agent/organ_prior.h"
#include "agent/planner.h"
#include "agent/segmentation.h"
#include "agent/safety.h"

namespace russ::rt {

// What the runtime knows during one examination (never ground truth).
struct ExamState {
  std::string patient_position;          // believed: the guideline's start position, then the patient's answers
  std::vector<PointCloud> views;         // RGB-D views of the current capture
  std::string views_position;            // patient position when they were captured
  PointCloud cloud;                      // fused views
  std::optional<BodyFrame> body;         // registered body model
  std::optional<PlanRequest> request;    // the last plan_trajectory request
  std::vector<PathNode> nodes;           // current path (body coordinates)
  Trajectory trajectory;                 // current path projected and oriented
  double tilt_rad = 0;                   // in-plane tilt correction from adjust_contact
  double force_offset_n = 0;             // force added by adjust_contact on top of the requested force
  std::vector<UltrasoundFrame> last_sweep;
  double last_force_n = 0;
  int sweeps = 0;
  double refined_shift_mm = 0;           // total refinement shift applied
  int search_moves = 0;                  // moves across the image plane after the organ was not found
  double search_shift_mm = 0;            // their sum (along the probe's elevation axis)
  BreathState last_sweep_breath = BreathState::Free;  // held throughout / not held / held at the start only
  ProbeAim aim;                          // the plan's angling toward a landmark against the bed (re-applied on re-projection)
};

struct ToolResult {
  std::string tool;
  std::string status = "ok";             // ok | invalid | refused | failed
  nlohmann::json observes = nlohmann::json::object();  // exactly the catalog's observation variables
  nlohmann::json details = nlohmann::json::object();   // everything else worth logging
  std::string observation;               // one sentence for the prompt
  bool terminal = false;
  std::string finish_status;             // finish: success | failed
  nlohmann::json to_json() const;
};

class ToolBox {
 public:
  ToolBox(const ToolCatalog& catalog, Devices devices, const Atlas& atlas, const std::string& patient_position,
          const SafetyLimits& limits = {});
  ToolResult run(const ToolCall& call);

  const ExamState& state() const { return state_; }
  int safety_refusals() const { return arm_.refusals(); }
  const SafetySupervisor& supervisor() const { return sup_; }
  // What refine_trajectory sees of `organ` in each frame of the last sweep: segmentation candidates, less those
  // where the population atlas says the organ cannot lie, less those that do not form a track through the sweep.
  std::vector<Detection> detect_in_sweep(const std::string& organ) const;
  // Diagnostics: every segmentation candidate per frame of the last sweep with its atlas distance (prior_mm).
  std::vector<std::vector<Detection>> sweep_candidates(const std::string& organ) const;

 private:
  ToolResult execute_robot(const nlohmann::json& a);
  ToolResult plan_trajectory(const nlohmann::json& a);
  ToolResult adjust_contact(const nlohmann::json& a);
  ToolResult voice_guidance(const nlohmann::json& a);
  ToolResult refine_trajectory(const nlohmann::json& a);
  ToolResult finish(const nlohmann::json& a);
  std::optional<Pose> named_pose(const std::string& name) const;
  std::vector<Pose> side_views() const;
  // After the patient moved: new RGB-D views, a new body registration, the path carried over; "" or why not.
  std::string recapture_and_reproject(double speed_mm_s);
  // Farthest (mm) a detection's centroid may lie from where the atlas puts the organ: 25 mm, more for large
  // sections (the centroid of a large component that merged with the tissue around the organ drifts outward).
  static double prior_gate_mm(double area_mm2) { return std::max(25.0, 0.4 * std::sqrt(area_mm2)); }
  Trajectory corrected_trajectory() const;

  const ToolCatalog& catalog_;
  Devices dev_;
  const Atlas& atlas_;
  SafetySupervisor sup_;
  SafeArm arm_;
  ExamState state_;
};

}  // namespace russ::rt
