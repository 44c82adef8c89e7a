// russ sim — the simulated examination room: `scan` runs one guideline on one virtual patient (expert
// policy), `patient` renders a patient (depth image, sample frames, landmarks), `coverage` runs every
// guideline over many seeds and reports the success rate and which annotation branches were taken.
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <map>
#include <set>
#include <thread>
#include <atomic>

#include "app/commands.h"
#include "common/error.h"
#include "common/files.h"
#include "guidelines/handbook.h"
#include "guidelines/workflow.h"
#include "runtime/ros_backend.h"
#include "agent/scan.h"
#include "agent/sim_backend.h"
#include "sim/image_io.h"

namespace russ::app {

using nlohmann::json;

namespace {

struct SimArgs {
  std::string guideline, policy = "expert", out, split = "all";
  uint64_t seed = 0;
  int seeds = 20, branch_seeds = 100, max_steps = 0, first_seed = 0, jobs = 1;
  bool json_out = false, diagnose = false;
};

void cmd_scan(const SimArgs& a) {
  if (a.policy != "expert") fail("unknown policy '" + a.policy + "'", "only --policy expert is available in the simulator command");
  const Handbook hb = Handbook::load(handbook_dir());
  const Guideline& g = hb.get(a.guideline);
  rt::EpisodeOptions opt;
  opt.max_steps = a.max_steps;
  const rt::ScanOutcome o = rt::run_sim_scan(hb, g, a.seed, nullptr, a.out, opt, "", a.diagnose);
  if (a.json_out) {
    std::cout << o.summary.dump() << "\n";
    return;
  }
  for (const rt::StepRecord& s : o.episode.history.steps)
    std::printf("%2d %-18s %s\n", s.step, s.call ? s.call->name.c_str() : "<unparsed>", s.observation.c_str());
  std::printf("%s: %s after %zu steps (%.0f ms)%s\n", g.id.c_str(), o.success.success ? "SUCCESS" : "FAILURE",
              o.episode.history.steps.size(), o.episode.wall_ms,
              o.success.success ? "" : (" — " + o.success.failure).c_str());
  if (a.diagnose)
    for (const json& d : o.summary.at("diagnosis")) std::printf("%s\n", d.dump().c_str());
  if (!a.out.empty()) std::printf("wrote %s/episode.jsonl, summary.json and sweep images\n", a.out.c_str());
}

void cmd_patient(const SimArgs& a) {
  if (a.out.empty()) fail("russ sim patient needs --out DIR");
  make_dirs(a.out);
  const sim::World w(a.seed, sim::Position::Supine, sim::Organ::Liver);
  const sim::Patient& P = w.patient();
  // Depth image from the overview pose.
  sim::Rigid cam;
  cam.R << 0, -1, 0, -1, 0, 0, 0, 0, -1;
  cam.t = sim::Vec3(0.08, 0.0, 0.75);
  sim::write_png(a.out + "/depth_overview.png", sim::depth_colormap(sim::capture_depth(w, cam, {}, a.seed)));
  // One frame over each of a few organs, probe on the skin above the organ centre along the body radius.
  const sim::Rigid B = w.body_pose();
  json organs = json::object();
  for (sim::Organ o : {sim::Organ::Liver, sim::Organ::KidneyRight, sim::Organ::Aorta, sim::Organ::Bladder, sim::Organ::Spleen}) {
    const sim::Vec3 c = P.organ_center(o);
    organs[sim::organ_name(o)] = {c.x(), c.y(), c.z()};
    double phi = std::atan2(c.x() / P.torso().a, -c.z() / P.torso().b);
    if (std::cos(phi) > -0.2) phi = phi > 0 ? 2.0 : -2.0;  // stay on the upper (reachable) half
    const sim::Vec3 p = B.apply(P.torso().surface(c.y(), phi)), n = B.rotate(P.torso().normal(c.y(), phi));
    sim::Rigid probe;
    probe.R.col(2) = -n;
    probe.R.col(0) = (-n).cross(B.rotate(sim::Vec3::UnitY())).normalized();
    probe.R.col(1) = probe.R.col(2).cross(probe.R.col(0));
    probe.t = p;
    sim::write_png(a.out + "/us_" + sim::organ_name(o) + ".png", sim::scan_convert(sim::render_frame(w, probe, 8.0)));
  }
  json lm = json::object();
  for (const auto& [code, p] : P.landmarks()) lm[code] = {p.x(), p.y(), p.z()};
  const sim::PatientTraits& t = P.traits();
  const json info = {{"seed", a.seed},
                     {"torso_m", {{"a", P.torso().a}, {"b", P.torso().b}, {"y0", P.torso().y0}, {"y1", P.torso().y1}}},
                     {"habitus", t.habitus}, {"fat_m", t.fat_m}, {"stiffness_n_per_mm", t.stiffness_n_per_mm},
                     {"conformity_mm", t.conformity_mm}, {"resp_free_m", t.resp_free_m}, {"resp_deep_m", t.resp_deep_m},
                     {"breath_hold_fail_p", t.breath_hold_fail_p}, {"move_p", t.move_p},
                     {"gas_obscures_target", t.gas_obscures_target}, {"shapes", P.shapes().size()},
                     {"landmarks_body_m", lm}, {"organ_centres_body_m", organs}};
  write_file_atomic(a.out + "/patient.json", info.dump(2) + "\n");
  std::printf("wrote %s/patient.json, depth_overview.png and us_*.png\n", a.out.c_str());
}

// Every possible annotation outcome of a guideline.
std::set<std::string> possible_branches(const Guideline& g) {
  std::set<std::string> s;
  for (const GuidelineStep& st : g.steps) {
    if (st.when) s.insert(st.id + ".when.applies"), s.insert(st.id + ".when.skipped");
    if (st.then) s.insert(st.id + ".then.jump"), s.insert(st.id + ".then.next");
  }
  return s;
}

// The load average, printed next to wall-clock numbers (the machine is shared).
std::string load_average() {
  std::ifstream f("/proc/loadavg");
  std::string s;
  std::getline(f, s);
  const size_t sp = s.find(' ', s.find(' ', s.find(' ') + 1) + 1);
  return sp == std::string::npos ? "unknown" : s.substr(0, sp);
}

void cmd_coverage(const SimArgs& a) {
  const Handbook hb = Handbook::load(handbook_dir());
  rt::EpisodeOptions opt;
  opt.max_steps = a.max_steps;
  const std::vector<const Guideline*> gs = a.guideline.empty() ? hb.split(a.split) : std::vector<const Guideline*>{&hb.get(a.guideline)};
  const int n = std::max(a.seeds, a.branch_seeds);
  // Every (guideline, seed) examination on `jobs` threads (one simulator and expert per episode, so the
  // outcomes do not depend on the thread count); only the summaries and branch sets are kept.
  struct Result {
    bool success = false;
    std::string failure;
    int steps = 0;
    std::set<std::string> branches;
  };
  std::vector<Result> res(gs.size() * size_t(n));
  std::atomic<size_t> next{0};
  std::vector<std::exception_ptr> errors(size_t(std::max(1, a.jobs)));
  std::vector<std::thread> pool;
  for (int w = 0; w < std::max(1, a.jobs); ++w)
    pool.emplace_back([&, w] {
      try {
        for (size_t j = next++; j < res.size(); j = next++) {
          const rt::ScanOutcome o = rt::run_sim_scan(hb, *gs[j / size_t(n)], uint64_t(a.first_seed) + j % size_t(n), nullptr, "", opt);
          Result& r = res[j];
          r.success = o.success.success;
          r.failure = o.success.failure;
          r.steps = int(o.episode.history.steps.size());
          for (const rt::BranchEvent& b : o.branches) r.branches.insert(b.key());
        }
      } catch (...) {
        errors[size_t(w)] = std::current_exception();
        next = res.size();
      }
    });
  for (auto& t : pool) t.join();
  for (auto& e : errors)
    if (e) std::rethrow_exception(e);
  json rows = json::array();
  int total = 0, ok = 0, nb_possible = 0, nb_taken = 0;
  for (size_t gi = 0; gi < gs.size(); ++gi) {
    const Guideline* g = gs[gi];
    const std::set<std::string> possible = possible_branches(*g);
    std::set<std::string> taken;
    int g_ok = 0, g_ok_all = 0, most_steps = 0;
    json failed_seeds = json::array();
    for (int s = 0; s < n; ++s) {
      const Result& r = res[gi * size_t(n) + size_t(s)];
      taken.insert(r.branches.begin(), r.branches.end());
      most_steps = std::max(most_steps, r.steps);
      if (s < a.seeds) {
        ++total;
        if (r.success) ++ok, ++g_ok;
        else failed_seeds.push_back({{"seed", a.first_seed + s}, {"failure", r.failure}});
      }
      if (r.success) ++g_ok_all;
    }
    json missing = json::array();
    for (const auto& b : possible)
      if (!taken.count(b)) missing.push_back(b);
    nb_possible += int(possible.size());
    nb_taken += int(possible.size() - missing.size());
    rows.push_back({{"guideline", g->id}, {"success", g_ok}, {"seeds", a.seeds}, {"success_all_seeds", g_ok_all},
                    {"branch_seeds", n}, {"branches", possible.size()}, {"branches_taken", possible.size() - missing.size()},
                    {"missing", missing}, {"failed", failed_seeds}, {"most_steps", most_steps},
                    {"worst_case_steps", worst_case_steps(*g)}});
    if (!a.json_out)
      std::printf("%-28s success %2d/%d (%3d/%d seeds)  branches %zu/%zu  steps <= %d (limit %d)%s\n", g->id.c_str(), g_ok, a.seeds,
                  g_ok_all, n, possible.size() - missing.size(), possible.size(), most_steps,
                  a.max_steps > 0 ? a.max_steps : worst_case_steps(*g), missing.empty() ? "" : ("  missing " + missing.dump()).c_str());
  }
  const json report = {{"guidelines", rows}, {"episodes", total}, {"successes", ok}, {"first_seed", a.first_seed},
                       {"success_rate", total ? double(ok) / total : 0.0}, {"branches", nb_possible},
                       {"branches_taken", nb_taken}, {"load_average", load_average()}};
  if (a.json_out) std::cout << report.dump(2) << "\n";
  else
    std::printf("success %d/%d = %.1f%% over seeds %d-%d x %zu guidelines; branches taken %d/%d (over %d seeds); load average %s\n",
                ok, total, total ? 100.0 * ok / total : 0.0, a.first_seed, a.first_seed + a.seeds - 1, rows.size(), nb_taken,
                nb_possible, n, load_average().c_str());
}

}  // namespace

void register_sim(CLI::App& app) {
  auto* sim = app.add_subcommand("sim", "Simulated examinations: virtual patient, scanner, robot tools, expert");
  sim->require_subcommand(1);
  static SimArgs a;
  auto* scan = sim->add_subcommand("scan", "Run one guideline on one virtual patient with the expert policy");
  scan->add_option("--guideline", a.guideline, "Guideline id (russ guidelines list)")->required();
  scan->add_option("--seed", a.seed, "Patient seed");
  scan->add_option("--policy", a.policy, "Policy (expert)");
  scan->add_option("--out", a.out, "Directory for episode.jsonl, summary.json and sweep PNGs");
  scan->add_option("--max-steps", a.max_steps, "Step limit (default 0 = the guideline's worst-case length from its annotations)");
  scan->add_flag("--diagnose", a.diagnose, "Also compare the target's segmentation in the final sweep with the ground truth (developers)");
  scan->add_flag("--json", a.json_out, "Print one JSON object {guideline, seed, success, steps, tools, branches, failure}");
  scan->callback([] { cmd_scan(a); });
  auto* pat = sim->add_subcommand("patient", "Render a virtual patient: depth image, sample frames, landmarks");
  pat->add_option("--seed", a.seed, "Patient seed");
  pat->add_option("--out", a.out, "Output directory")->required();
  pat->callback([] { cmd_patient(a); });
  auto* cov = sim->add_subcommand("coverage", "Success rate and annotation-branch coverage of the expert");
  cov->add_option("--seeds", a.seeds, "Seeds 0..N-1 for the success rate (default 20)");
  cov->add_option("--branch-seeds", a.branch_seeds, "Seeds 0..M-1 searched for branch coverage (default 100)");
  cov->add_option("--split", a.split, "train | heldout | all");
  cov->add_option("--guideline", a.guideline, "Only this guideline (instead of --split)");
  cov->add_option("--first-seed", a.first_seed, "First seed (default 0)");
  cov->add_option("--max-steps", a.max_steps, "Step limit (default 0 = each guideline's worst-case length)");
  cov->add_option("--jobs", a.jobs, "Examinations run in parallel threads (default 1; results do not depend on it)");
  cov->add_flag("--json", a.json_out, "Print the report as JSON");
  cov->callback([] { cmd_coverage(a); });

  // The simulated robot behind ROS topics (docs/ros.md): what `russ run --backend ros` drives in tests.
  static rt::SimRobotNodeOptions node;
  static std::string node_guideline, ros_config;
  auto* rn = sim->add_subcommand("robot-node", "Serve the simulated robot (arm, probe, RGB-D, patient) on ROS topics for one guideline's patient");
  rn->add_option("--guideline", node_guideline, "Guideline id: the patient setup (position, organ, side)")->required();
  rn->add_option("--seed", node.seed, "Patient seed (the same as russ run's --seed for the same examination)");
  rn->add_option("--ros-config", ros_config, "ROS config (configs/ros.json form): master, topic names, frames");
  rn->add_option("--rate-hz", node.rate_hz, "State publication rate (default 100)");
  rn->add_option("--log", node.log_path, "JSON lines of every executed motion and fault");
  rn->add_option("--stale-after-waypoints", node.stale_after_waypoints, "Fault: stop publishing the state after this many sweep waypoints");
  rn->add_option("--stale-for-s", node.stale_for_s, "Fault: how long the state stays away (default: for good)");
  rn->add_option("--exit-after-waypoints", node.exit_after_waypoints, "Fault: exit at once (code 3) after this many sweep waypoints");
  rn->callback([] {
    const Handbook hb = Handbook::load(handbook_dir());
    const Guideline& g = hb.get(node_guideline);
    node.position = g.patient_position;
    node.organ = g.organ;
    node.side = g.side;
    if (!ros_config.empty()) {
      const rt::RosOptions ro = rt::load_ros_options(ros_config);
      node.master_uri = ro.master_uri;
      node.topics = ro.topics;
      node.base_frame = ro.base_frame;
      node.ultrasound_params = ro.ultrasound_params;
    }
    const int rc = rt::run_sim_robot_node(node);
    if (rc != 0) std::exit(rc);
  });
}

}  // namespace russ::app
