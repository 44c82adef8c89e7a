// The robot tools over the device interfaces (see tools.h).
#include "agent/tools.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <optional>

#include "common/error.h"
#include "agent/confidence_map.h"
#include "agent/organ_prior.h"
#include "agent/segmentation.h"

namespace russ::rt {

using nlohmann::json;

namespace {
constexpr double kPi = 3.14159265358979323846;

std::string num(double v, int digits = 1) {
  char b[64];
  std::snprintf(b, sizeof b, "%.*f", digits, v);
  return b;
}
double get_num(const json& a, const char* k, double dflt) { return a.contains(k) ? a.at(k).get<double>() : dflt; }
std::string get_str(const json& a, const char* k, const std::string& dflt = "") {
  return a.contains(k) ? a.at(k).get<std::string>() : dflt;
}
ToolResult failed(const std::string& tool, const std::string& why) {
  ToolResult r;
  r.tool = tool;
  r.status = "failed";
  r.observation = why;
  return r;
}
// Pose looking straight down (camera / probe axis = -z) at p.
Pose look_down(const Vec3& p) {
  Pose q;
  q.p = p;
  q.R << 0, -1, 0, -1, 0, 0, 0, 0, -1;
  return q;
}
}  // namespace

json ToolResult::to_json() const {
  json j = {{"tool", tool}, {"status", status}, {"observes", observes}, {"details", details}, {"observation", observation}};
  if (terminal) j["finish_status"] = finish_status;
  return j;
}

ToolBox::ToolBox(const ToolCatalog& catalog, Devices devices, const Atlas& atlas, const std::string& position,
                 const SafetyLimits& limits)
    : catalog_(catalog), dev_(devices), atlas_(atlas), sup_(limits), arm_(*devices.arm, sup_) {
  state_.patient_position = position;
}

ToolResult ToolBox::run(const ToolCall& call) {
  const auto violations = catalog_.validate(call);
  if (!violations.empty()) {
    ToolResult r;
    r.tool = call.name;
    r.status = "invalid";
    std::string msg;
    for (const auto& v : violations) msg += (msg.empty() ? "" : "; ") + v.message;
    r.observation = "Invalid call to " + call.name + ": " + msg + ". Nothing was executed.";
    r.details["violations"] = json::array();
    for (const auto& v : violations) r.details["violations"].push_back({{"path", v.path}, {"message", v.message}});
    return r;
  }
  try {
    ToolResult r;
    const json& a = call.arguments;
    if (call.name == "execute_robot") r = execute_robot(a);
    else if (call.name == "plan_trajectory") r = plan_trajectory(a);
    else if (call.name == "adjust_contact") r = adjust_contact(a);
    else if (call.name == "voice_guidance") r = voice_guidance(a);
    else if (call.name == "refine_trajectory") r = refine_trajectory(a);
    else if (call.name == "finish") r = finish(a);
    else r = failed(call.name, "The catalog lists tool " + call.name + " but this runtime does not implement it.");
    r.tool = call.name;
    return r;
  } catch (const Error& e) {
    return failed(call.name, std::string("The ") + call.name + " tool failed: " + e.what());
  }
}

std::optional<Pose> ToolBox::named_pose(const std::string& name) const {
  if (name == "rgbd_overview") return look_down(Vec3(0.05, 0.0, 0.95));
  if (name == "home") return look_down(Vec3(0.08, 0.45, 0.6));
  if (name == "approach") {
    if (state_.trajectory.waypoints.empty()) return std::nullopt;
    const Waypoint& w = state_.trajectory.waypoints.front();
    Pose p = w.pose;
    p.p = w.surface_point + 0.10 * w.normal;
    return p;
  }
  return std::nullopt;
}

Trajectory ToolBox::corrected_trajectory() const {
  Trajectory t = state_.trajectory;
  if (state_.tilt_rad == 0) return t;
  const Mat3 Ry = Eigen::AngleAxisd(state_.tilt_rad, Vec3::UnitY()).toRotationMatrix();
  for (Waypoint& w : t.waypoints) w.pose.R = w.pose.R * Ry;
  return t;
}

ToolResult ToolBox::execute_robot(const json& a) {
  const std::string target = get_str(a, "target"), purpose = get_str(a, "purpose");
  const double speed = a.at("speed_mm_s").get<double>();
  ToolResult r;
  r.observes = {{"frames", 0}, {"captured_views", 0}, {"patient_moved", false}, {"breath_held", false}};
  if (target == "pose") {
    if (!a.contains("pose")) return failed("execute_robot", "execute_robot with target pose needs a 'pose' (rgbd_overview, home or approach); nothing was moved.");
    const std::string name = a.at("pose").get<std::string>();
    const auto pose = named_pose(name);
    if (!pose) return failed("execute_robot", "The approach pose needs a planned trajectory; call plan_trajectory first.");
    std::vector<Pose> stops = {*pose};
    if (purpose == "rgbd_capture")  // overview plus two views from either flank
      for (const Pose& v : side_views()) stops.push_back(v);
    state_.views.clear();
    int captured = 0;
    for (const Pose& s : stops) {
      const MotionResult m = arm_.move_to(s, speed);
      if (!m.ok) {
        r.status = "refused";
        r.observation = m.message;
        return r;
      }
      if (purpose == "rgbd_capture") {
        state_.views.push_back(dev_.camera->capture());
        ++captured;
      }
    }
    if (captured > 0) {
      state_.views_position = state_.patient_position;
      state_.cloud = fuse_views(state_.views);
      state_.body = register_body(state_.cloud, state_.patient_position);
      r.details["cloud_points"] = state_.cloud.points.size();
      r.details["body_length_m"] = state_.body->length;
    }
    const PatientStatus st = dev_.patient->status();
    r.observes["captured_views"] = captured;
    r.observes["patient_moved"] = st.moved;
    r.observes["breath_held"] = st.breath_held;
    r.observation = "Robot moved to the " + name + " pose at " + num(speed, 0) + " mm/s" +
                    (captured ? "; captured " + std::to_string(captured) + " RGB-D views and fused " +
                                    std::to_string(state_.cloud.points.size()) + " surface points."
                              : ".");
    return r;
  }
  // Sweep along the current trajectory.
  if (state_.trajectory.waypoints.empty())
    return failed("execute_robot", "No trajectory is planned; call plan_trajectory before a scan.");
  const double requested = get_num(a, "force_n", 5.0);
  const double force = requested + state_.force_offset_n;
  const Trajectory traj = corrected_trajectory();
  const bool held_before = dev_.patient->status().breath_held;
  std::vector<UltrasoundFrame> frames;
  const MotionResult m = arm_.follow(traj, speed, force, [&](size_t) { frames.push_back(dev_.probe->acquire()); });
  if (!m.ok) {
    r.status = "refused";
    r.observation = m.message;
    return r;
  }
  const PatientStatus st = dev_.patient->status();
  const bool held = held_before && st.breath_held;
  state_.last_sweep = std::move(frames);
  state_.last_force_n = force;
  state_.last_sweep_breath = held ? BreathState::Held : held_before ? BreathState::Mixed : BreathState::Free;
  ++state_.sweeps;
  // The patient moved: the surface the plan was projected on is stale. Look again (the three RGB-D views),
  // register the body anew and carry the path over in body coordinates, so the next sweep follows the patient.
  std::string replanned;
  if (st.moved && state_.body && !state_.nodes.empty() && state_.request) {
    const std::string why = recapture_and_reproject(speed);
    replanned = why.empty() ? "; re-captured the RGB-D views and carried the path over to the patient's new position"
                            : "; " + why;
    r.details["replanned_after_movement"] = why.empty();
  }
  r.observes["frames"] = int(state_.last_sweep.size());
  r.observes["patient_moved"] = st.moved;
  r.observes["breath_held"] = held;
  r.details["force_n"] = force;
  r.details["path_length_mm"] = traj.length_m() * 1e3;
  r.details["frame_ids"] = json::array();
  for (const auto& f : state_.last_sweep) r.details["frame_ids"].push_back(f.id);
  r.observation = "Swept " + std::to_string(state_.last_sweep.size()) + " frames along the " +
                  num(traj.length_m() * 100) + " cm trajectory at " + num(speed, 0) + " mm/s with " + num(force) + " N" +
                  (state_.force_offset_n > 0 ? " (" + num(requested) + " N requested + " + num(state_.force_offset_n) + " N contact correction)" : "") +
                  (held_before ? (held ? "; the breath was held throughout" : "; the patient resumed breathing during the sweep") : "") +
                  (st.moved ? "; the patient moved during the sweep" + replanned + "." : "; the patient stayed still.");
  return r;
}

std::string ToolBox::recapture_and_reproject(double speed) {
  std::vector<Pose> stops = {*named_pose("rgbd_overview")};
  for (const Pose& v : side_views()) stops.push_back(v);
  std::vector<PointCloud> views;
  for (const Pose& s : stops) {
    const MotionResult m = arm_.move_to(s, speed);
    if (!m.ok) return "could not re-capture the views (" + m.message + "); the plan was kept";
    views.push_back(dev_.camera->capture());
  }
  PointCloud cloud = fuse_views(views);
  BodyFrame body;
  try {
    body = register_body(cloud, state_.patient_position);
  } catch (const Error& e) {
    return std::string("could not register the body in the new views; the plan was kept");
  }
  // Nodes are body coordinates of the old registration: the same (y, phi) on the new registration is the same
  // place on the patient.
  Plan plan = project_nodes(cloud, body, state_.nodes, state_.request->orientation);
  if (!plan.ok) return "the path could not be projected on the new views; the plan was kept";
  aim_probe(plan, body, state_.aim);
  state_.views = std::move(views);
  state_.views_position = state_.patient_position;
  state_.cloud = std::move(cloud);
  state_.body = body;
  state_.nodes = plan.nodes;
  state_.trajectory = plan.trajectory;
  return "";
}

std::vector<Pose> ToolBox::side_views() const {
  // Two views from either flank, 0.65 m from the bed's long axis, looking at it.
  std::vector<Pose> v;
  for (double ang : {0.7, -0.7}) {
    Pose q;
    const Vec3 axis(0.08, 0.0, 0.12);
    q.p = axis + 0.65 * Vec3(0, std::sin(ang), std::cos(ang));
    const Vec3 z = (axis - q.p).normalized(), xw(1, 0, 0);
    q.R.col(2) = z;
    q.R.col(1) = -xw;  // image "down" toward the feet
    q.R.col(0) = q.R.col(1).cross(z);
    v.push_back(q);
  }
  return v;
}

std::vector<std::vector<Detection>> ToolBox::sweep_candidates(const std::string& organ) const {
  const std::string key = atlas_organ_key(atlas_, organ, state_.request ? state_.request->side : "");
  std::vector<std::vector<Detection>> cands;
  for (const UltrasoundFrame& f : state_.last_sweep) {
    std::vector<Detection> c = segment_candidates(f, organ);
    if (state_.body)
      for (Detection& d : c) {
        if (!d.found) continue;
        const auto prior = atlas_organ_distance(atlas_, *state_.body, key, d.position, state_.last_sweep_breath);
        if (prior) d.prior_mm = *prior * 1e3;
      }
    cands.push_back(std::move(c));
  }
  return cands;
}

std::vector<Detection> ToolBox::detect_in_sweep(const std::string& organ) const {
  // Candidates per frame that fit the organ's appearance, less those where the organ cannot lie (population
  // atlas, for the breathing state of the sweep), then only candidates that form a track through the sweep.
  std::vector<std::vector<Detection>> cands = sweep_candidates(organ);
  for (std::vector<Detection>& c : cands) {
    std::vector<Detection> kept;
    for (const Detection& d : c)
      if (d.found && d.prior_mm <= prior_gate_mm(d.area_mm2)) kept.push_back(d);
    if (kept.empty()) {
      Detection none;
      none.shadowed_fraction = c.front().shadowed_fraction;
      kept.push_back(none);
    }
    c = std::move(kept);
  }
  return track_detections(cands);
}

ToolResult ToolBox::plan_trajectory(const json& a) {
  ToolResult r;
  r.observes = {{"planned", false}, {"waypoints", 0}, {"path_length_mm", 0.0}};
  if (!state_.body) {
    r.status = "failed";
    r.observation = "No RGB-D views have been captured; move to rgbd_overview with purpose rgbd_capture first.";
    return r;
  }
  if (state_.views_position != state_.patient_position) {
    r.status = "failed";
    r.observation = "The patient changed position after the RGB-D capture; capture new views before planning.";
    return r;
  }
  PlanRequest req{a.at("organ"), a.at("side"), a.at("start"), a.at("end"), a.at("probe_orientation")};
  const Plan plan = plan_path(state_.cloud, *state_.body, atlas_, req);
  if (!plan.ok) {
    r.status = "failed";
    r.observation = "Planning failed: " + plan.message + ".";
    return r;
  }
  state_.request = req;
  state_.nodes = plan.nodes;
  state_.trajectory = plan.trajectory;
  state_.aim = plan.aim;
  state_.tilt_rad = 0;
  state_.refined_shift_mm = 0;
  state_.search_moves = 0;
  state_.search_shift_mm = 0;
  const double len = plan.trajectory.length_m() * 1e3;
  r.observes = {{"planned", true}, {"waypoints", int(plan.trajectory.waypoints.size())}, {"path_length_mm", std::round(len * 10) / 10}};
  r.details["notes"] = plan.notes;
  std::string notes;
  for (const auto& n : plan.notes) notes += " Note: " + n + ".";
  r.observation = "Planned a " + req.orientation + " " + req.organ + " sweep from " + req.start + " to " + req.end + ": " +
                  std::to_string(plan.trajectory.waypoints.size()) + " waypoints over " + num(len / 10) +
                  " cm on the body surface." + notes;
  return r;
}

ToolResult ToolBox::adjust_contact(const json& a) {
  ToolResult r;
  const double min_conf = a.at("min_confidence"), step = a.at("force_step_n"), max_force = a.at("max_force_n");
  if (state_.last_sweep.empty()) return failed("adjust_contact", "There is no recorded sweep to evaluate; scan first.");
  // Confidence maps of three frames spread over the sweep.
  const auto& sw = state_.last_sweep;
  std::vector<size_t> pick = {sw.size() / 6, sw.size() / 2, (5 * sw.size()) / 6};
  pick.erase(std::unique(pick.begin(), pick.end()), pick.end());
  double mean = 0, bary = 0, coupled = 0;
  for (size_t i : pick) {
    const ConfidenceMap cm = confidence_map(sw[i].data, sw[i].lines, sw[i].samples);
    const ContactMetrics m = contact_metrics(cm, sw[i].fov_rad, sw[i].depth_m);
    mean += m.mean_confidence / pick.size();
    bary += m.barycentre_rad / pick.size();
    coupled += m.coupled_fraction / pick.size();
  }
  const std::string contact = mean >= min_conf ? "good" : coupled < 0.2 ? "none" : "poor";
  bool adjusted = false, limit = false;
  std::string what;
  if (contact != "good") {
    // Tilt toward the confident side (Chatelain et al. 2017: rotate by the confidence barycentre angle).
    // Capped at 22° in total so that, with an aimed probe (≤ 18°), the tilt from the skin normal stays under
    // the supervisor's 30°.
    const double dtilt = std::clamp(1.5 * bary, -22 * kPi / 180 - state_.tilt_rad, 22 * kPi / 180 - state_.tilt_rad);
    if (std::abs(dtilt) > 1.0 * kPi / 180 && std::abs(state_.tilt_rad + dtilt) <= 22 * kPi / 180 + 1e-9) {
      state_.tilt_rad += dtilt;
      adjusted = true;
      what += "tilted the probe " + num(std::abs(dtilt) * 180 / kPi) + "° toward the " + (dtilt > 0 ? "+x" : "-x") + " side";
    }
    const double current = state_.last_force_n;
    if (current + step <= max_force + 1e-9 && step > 0) {
      state_.force_offset_n += step;
      adjusted = true;
      what += std::string(what.empty() ? "" : " and ") + "raised the force by " + num(step) + " N to " + num(current + step) + " N";
    } else {
      limit = true;
    }
  } else {
    limit = state_.last_force_n >= max_force - 1e-9;
  }
  r.observes = {{"contact", contact}, {"mean_confidence", std::round(mean * 1000) / 1000}, {"contact_adjusted", adjusted},
                {"force_limit_reached", limit}};
  r.details = {{"barycentre_deg", bary * 180 / kPi}, {"coupled_fraction", coupled}, {"tilt_deg", state_.tilt_rad * 180 / kPi},
               {"force_offset_n", state_.force_offset_n}};
  r.observation = "Contact is " + contact + " (mean confidence " + num(mean, 2) + " against " + num(min_conf, 2) + ")" +
                  (adjusted ? "; " + what + " for the next sweep." : contact == "good" ? "; no adjustment needed." : "; the force limit of " + num(max_force) + " N is reached, nothing was changed.");
  return r;
}

ToolResult ToolBox::voice_guidance(const json& a) {
  const std::string ins = a.at("instruction"), msg = a.at("message");
  const double dur = get_num(a, "duration_s", 15.0);
  const PatientAnswer ans = dev_.patient->say(ins, msg, dur);
  ToolResult r;
  if (ans.position != state_.patient_position) {
    state_.patient_position = ans.position;
    state_.trajectory = {};  // the plan belongs to the old position
    state_.nodes.clear();
  }
  r.observes = {{"breath_held", ans.breath_held}, {"patient_compliant", ans.complied}, {"patient_position", ans.position}};
  r.details["spoken"] = msg;
  r.observation = "Said to the patient: \"" + msg + "\" " + ans.words;
  return r;
}

ToolResult ToolBox::refine_trajectory(const json& a) {
  ToolResult r;
  const std::string organ = a.at("organ");
  const double tol = a.at("tolerance_mm"), max_shift = a.at("max_shift_mm");
  r.observes = {{"organ_visible", false}, {"organ_centered", false}, {"offset_mm", 0.0}, {"trajectory_refined", false}, {"shadowing", false}};
  if (state_.last_sweep.empty()) return failed("refine_trajectory", "There is no recorded sweep to segment; scan first.");
  const OrganAppearance ap = organ_appearance(organ);
  const std::string key = atlas_organ_key(atlas_, organ, state_.request ? state_.request->side : "");
  const std::vector<Detection> det = detect_in_sweep(organ);
  double best_area = 0, shadow = 0;
  for (const Detection& d : det) {
    best_area = std::max(best_area, d.area_mm2);
    shadow += d.shadowed_fraction / det.size();
  }
  int found = 0;
  double wsum = 0, lat = 0;
  Vec3 centre = Vec3::Zero(), xaxis = Vec3::Zero();
  for (size_t i = 0; i < det.size(); ++i) {
    if (!det[i].found) continue;
    ++found;
    if (det[i].area_mm2 < 0.5 * best_area) continue;
    const double w = det[i].area_mm2;
    wsum += w;
    lat += w * det[i].lateral_mm;
    centre += w * det[i].position;
    xaxis += w * state_.last_sweep[i].probe_pose.R.col(0);
  }
  const bool visible = found >= 2 && best_area >= ap.min_area_mm2;
  const bool shadowing = shadow > 0.25;
  r.details = {{"frames_with_organ", found}, {"frames", det.size()}, {"best_area_mm2", best_area}, {"shadowed_fraction", shadow}};
  if (!visible) {
    r.observes["shadowing"] = shadowing;
    r.observation = "The " + organ + " was not found in the sweep (" + std::to_string(found) + " of " +
                    std::to_string(det.size()) + " frames)";
    // Search: the organ lies beside the swept planes, so move the path across them (along the probe's
    // elevation axis) by at most the allowed shift — what a sonographer does when the structure is not in
    // view. The first move goes toward where the population atlas expects the organ in this body (for the
    // breathing state of the sweep), or to one side when the atlas puts it in the swept planes already; the
    // second goes on toward the atlas position while it is still beside the planes, else to the other side
    // of the first plan. Two moves per plan. Shadowing is a window problem, not a miss, so a shadowed sweep
    // only gets the informed move toward the atlas position (a flank sweep between the ribs whose planes pass
    // beside the kidney); the blind moves to either side are left to unshadowed sweeps.
    std::optional<Vec3> expected;
    double el = 0;
    constexpr double kOnPlaneMm = 5;
    if (state_.body) expected = atlas_organ_position(atlas_, *state_.body, key, state_.last_sweep_breath);
    if (expected) {
      // Signed elevation distance of the expected centre from the nearest waypoint's image plane.
      double dmin = 1e9;
      for (const Waypoint& w : state_.trajectory.waypoints) {
        const double d = (w.surface_point - *expected).norm();
        if (d < dmin) dmin = d, el = (*expected - w.surface_point).dot(w.pose.R.col(1)) * 1e3;
      }
    }
    const bool toward_atlas = expected && std::abs(el) >= kOnPlaneMm && (state_.search_moves == 0 || el * state_.search_shift_mm > 0);
    if ((!shadowing || toward_atlas) && state_.body && !state_.nodes.empty() && state_.search_moves < 2 && max_shift > 0) {
      double m = 0;
      std::string why;
      if (toward_atlas) {
        m = std::clamp(el, -max_shift, max_shift);
        why = "toward where the " + organ + " usually lies (" + num(std::abs(el), 0) + " mm beside the image plane)";
      } else if (state_.search_moves == 0) {
        m = max_shift;
        why = "to search on one side";
      } else {
        const double side = state_.search_shift_mm >= 0 ? -1.0 : 1.0;
        m = side * max_shift - state_.search_shift_mm;  // to max_shift on the other side of the first plan
        why = "to search on the other side";
      }
      std::vector<PathNode> moved;
      for (const Waypoint& w : state_.trajectory.waypoints) {
        const Vec3 p = w.surface_point + w.pose.R.col(1) * (m * 1e-3);
        moved.push_back({state_.body->to_body(p).y(), state_.body->phi_of(p)});
      }
      Plan plan = project_nodes(state_.cloud, *state_.body, moved, state_.request->orientation);
      if (plan.ok) {
        aim_probe(plan, *state_.body, state_.aim);
        state_.nodes = plan.nodes;
        state_.trajectory = plan.trajectory;
        ++state_.search_moves;
        state_.search_shift_mm += m;
        r.observes["trajectory_refined"] = true;
        r.observation += "; moved the path " + num(std::abs(m)) + " mm across the image plane " + why + ".";
        return r;
      }
    }
    r.observation += shadowing ? "; large parts of the image are shadowed." : ".";
    return r;
  }
  const double offset = lat / wsum;
  centre /= wsum;
  xaxis.normalize();
  const bool centred = std::abs(offset) <= tol;
  r.details["organ_position_m"] = {centre.x(), centre.y(), centre.z()};
  bool refined = false;
  double shift = 0;
  if (!centred && state_.body && !state_.nodes.empty()) {
    // Shift along the image's lateral axis so that the beam through the re-projected waypoint passes through
    // the organ's 3-D centre (a plain surface shift under-corrects on a curved body: the normals turn).
    size_t ref = 0;
    double dmin = 1e9;
    for (size_t i = 0; i < state_.trajectory.waypoints.size(); ++i) {
      const double d = (state_.trajectory.waypoints[i].surface_point - centre).norm();
      if (d < dmin) dmin = d, ref = i;
    }
    const Vec3 p0 = state_.trajectory.waypoints[ref].surface_point;
    double best_s = std::clamp(offset, -max_shift, max_shift), best_lat = 1e9;
    for (double s = -max_shift; s <= max_shift + 1e-9; s += 1.0) {
      const Vec3 p = p0 + xaxis * (s * 1e-3);
      const auto h = project_radial(state_.cloud, *state_.body, state_.body->to_body(p).y(), state_.body->phi_of(p));
      if (!h) continue;
      const Vec3 beam = -h->normal;
      const Vec3 to_c = centre - h->point;
      const double lat_m = (to_c - beam * beam.dot(to_c)).dot(xaxis);
      if (std::abs(lat_m) < best_lat) best_lat = std::abs(lat_m), best_s = s;
    }
    shift = best_s;
    std::vector<PathNode> moved;
    for (size_t i = 0; i < state_.nodes.size(); ++i) {
      const Vec3 p = state_.trajectory.waypoints[i].surface_point + xaxis * (shift * 1e-3);
      moved.push_back({state_.body->to_body(p).y(), state_.body->phi_of(p)});
    }
    Plan plan = project_nodes(state_.cloud, *state_.body, moved, state_.request->orientation);
    if (plan.ok) aim_probe(plan, *state_.body, state_.aim);
    if (plan.ok && std::abs(shift) >= 0.5) {
      state_.nodes = plan.nodes;
      state_.trajectory = plan.trajectory;
      state_.refined_shift_mm += shift;
      refined = true;
    }
  }
  r.observes = {{"organ_visible", true}, {"organ_centered", centred}, {"offset_mm", std::round(offset * 10) / 10},
                {"trajectory_refined", refined}, {"shadowing", shadowing}};
  r.observation = "The " + organ + " is visible in " + std::to_string(found) + " of " + std::to_string(det.size()) +
                  " frames, " + num(std::abs(offset)) + " mm " + (offset >= 0 ? "toward +x" : "toward -x") + " of the image centre" +
                  (centred ? " (within " + num(tol, 0) + " mm); no refinement needed" :
                   refined ? "; shifted the trajectory by " + num(std::abs(shift)) + " mm and re-projected it" : "; the trajectory could not be re-projected") +
                  (shadowing ? "; parts of the image are shadowed." : ".");
  return r;
}

ToolResult ToolBox::finish(const json& a) {
  ToolResult r;
  r.terminal = true;
  r.finish_status = a.at("status");
  r.details["summary"] = get_str(a, "summary");
  r.observation = "Examination finished with status " + r.finish_status + ".";
  return r;
}

}  // namespace russ::rt
