// Planning on the fused point cloud: waypoints lie on the true skin, normals match the true surface
// normals, spacing is even; refinement measures the organ's true lateral offset and re-centres it.
#include <gtest/gtest.h>

#include <cmath>

#include "guidelines/handbook.h"
#include "agent/sim_backend.h"
#include "agent/tools.h"
#include "tests/agent/tool_fixtures.h"

using namespace russ;
using namespace russ::rt;

using tooltest::call;
using tooltest::catalog;

namespace {
const nlohmann::json& kCapture = tooltest::capture_args();
}  // namespace

TEST(Planner, WaypointsLieOnTheSkinWithItsNormals) {
  for (uint64_t seed : {1ULL, 2ULL, 3ULL}) {
    SimBackend sim(seed, "supine", "aorta", "midline");
    ToolBox tools(catalog(), sim.devices(), population_atlas(), "supine");
    ASSERT_EQ(tools.run(call("execute_robot", kCapture)).status, "ok");
    const ToolResult r = tools.run(call("plan_trajectory", {{"organ", "aorta"}, {"side", "midline"}, {"start", "xiphoid_process"},
                                                            {"end", "umbilicus"}, {"probe_orientation", "transverse"}}));
    ASSERT_EQ(r.status, "ok") << r.observation;
    EXPECT_TRUE(r.observes.at("planned").get<bool>());
    const auto& wps = tools.state().trajectory.waypoints;
    ASSERT_GT(wps.size(), 10u);
    const sim::Rigid inv = sim.world().body_pose().inverse();
    const sim::Torso& T = sim.world().patient().torso();
    for (size_t i = 0; i < wps.size(); ++i) {
      const sim::Vec3 q = inv.apply(wps[i].surface_point);
      EXPECT_NEAR(T.depth_below_skin(q), 0.0, 0.004) << "seed " << seed << " waypoint " << i;
      const double phi = std::atan2(q.x() / T.a, -q.z() / T.b);
      const sim::Vec3 n_true = sim.world().body_pose().rotate(T.normal(q.y(), phi));
      EXPECT_LT(std::acos(std::min(1.0, n_true.dot(wps[i].normal))) * 180 / 3.14159, 8.0) << "normal, waypoint " << i;
      EXPECT_NEAR(wps[i].pose.R.col(2).dot(-wps[i].normal), 1.0, 1e-6);  // probe along the inward normal
      if (i > 0) EXPECT_LT((wps[i].pose.p - wps[i - 1].pose.p).norm(), 0.008);
    }
  }
}

TEST(Planner, RefusesToPlanWithoutAnRgbdCapture) {
  SimBackend sim(1, "supine", "aorta", "midline");
  ToolBox tools(catalog(), sim.devices(), population_atlas(), "supine");
  const ToolResult r = tools.run(call("plan_trajectory", {{"organ", "aorta"}, {"side", "midline"}, {"start", "xiphoid_process"},
                                                          {"end", "umbilicus"}, {"probe_orientation", "transverse"}}));
  EXPECT_EQ(r.status, "failed");
  EXPECT_NE(r.observation.find("capture"), std::string::npos);
}

TEST(Refinement, RecoversTheTrueOffsetAndRecentres) {
  int checked = 0;
  for (uint64_t seed = 0; seed < 6; ++seed) {
    SimBackend sim(seed, "supine", "aorta", "midline");
    ToolBox tools(catalog(), sim.devices(), population_atlas(), "supine");
    tools.run(call("execute_robot", kCapture));
    // Plan on the midline without the organ offset so the aorta sits off-centre in a longitudinal plane's
    // lateral axis — use a transverse sweep whose lateral axis is left–right.
    ASSERT_EQ(tools.run(call("plan_trajectory", {{"organ", "pancreas"}, {"side", "midline"}, {"start", "xiphoid_process"},
                                                 {"end", "umbilicus"}, {"probe_orientation", "transverse"}})).status, "ok");
    const nlohmann::json sweep = {{"target", "trajectory"}, {"purpose", "scan"}, {"speed_mm_s", 15}, {"force_n", 10}};
    ASSERT_EQ(tools.run(call("execute_robot", sweep)).status, "ok");
    // Contact first, as every guideline does (a probe seated askew in its holder also turns the image).
    for (int k = 0; k < 3; ++k) {
      const ToolResult c = tools.run(call("adjust_contact", {{"min_confidence", 0.6}, {"force_step_n", 1}, {"max_force_n", 14}}));
      if (!c.observes.at("contact_adjusted").get<bool>()) break;
      tools.run(call("execute_robot", sweep));
    }
    // Ground-truth lateral offset of the aorta, over the frames that show most of it.
    double best = 0, lat = 0, w = 0;
    for (const auto& f : tools.state().last_sweep) best = std::max(best, sim.truth(f.id).visible_mm2);
    for (const auto& f : tools.state().last_sweep) {
      const auto& t = sim.truth(f.id);
      if (t.visible_mm2 >= 0.5 * best && best > 0) lat += t.visible_mm2 * t.lateral_mm, w += t.visible_mm2;
    }
    if (w == 0) continue;
    const double truth = lat / w;
    const ToolResult r = tools.run(call("refine_trajectory", {{"organ", "aorta"}, {"tolerance_mm", 3}, {"max_shift_mm", 40}}));
    ASSERT_EQ(r.status, "ok");
    ASSERT_TRUE(r.observes.at("organ_visible").get<bool>()) << r.observation;
    EXPECT_NEAR(r.observes.at("offset_mm").get<double>(), truth, std::max(4.0, 0.3 * std::abs(truth))) << "seed " << seed;
    if (r.observes.at("trajectory_refined").get<bool>()) {
      tools.run(call("execute_robot", sweep));
      double lat2 = 0, w2 = 0;
      for (const auto& f : tools.state().last_sweep) {
        const auto& t = sim.truth(f.id);
        lat2 += t.visible_mm2 * t.lateral_mm, w2 += t.visible_mm2;
      }
      ASSERT_GT(w2, 0);
      EXPECT_LT(std::abs(lat2 / w2), std::max(5.0, 0.4 * std::abs(truth))) << "re-centred, seed " << seed;
    }
    ++checked;
  }
  EXPECT_GE(checked, 4);
}
