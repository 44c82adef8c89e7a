// What refine_trajectory trusts and how sweeps follow the patient: detections must form a track through the
// sweep (one-frame blobs are rejected), the population-atlas prior puts an organ near where it is and far from
// other organs, the path is carried over after the patient moves, and the grid Cholesky of the confidence map
// solves grid systems exactly.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include <Eigen/SparseCholesky>

#include "agent/grid_cholesky.h"
#include "agent/organ_prior.h"
#include "agent/segmentation.h"
#include "agent/sim_backend.h"
#include "agent/tools.h"
#include "tests/agent/tool_fixtures.h"

using namespace russ;
using namespace russ::rt;

using tooltest::call;
using tooltest::catalog;

namespace {
const nlohmann::json& kCapture = tooltest::capture_args();

Detection at(double x_mm, double y_mm, double area = 300) {
  Detection d;
  d.found = true;
  d.area_mm2 = area;
  d.score = area;
  d.position = Vec3(x_mm, y_mm, 0) * 1e-3;
  return d;
}
}  // namespace

TEST(Tracking, ADetectionInOneFrameOnlyIsRejected) {
  // Frames 5 mm apart along y. A blob in frame 2 only, and nothing else.
  std::vector<std::vector<Detection>> frames(6, std::vector<Detection>{Detection{}});
  frames[2] = {at(30, 10)};
  std::vector<Detection> out = track_detections(frames);
  for (const Detection& d : out) EXPECT_FALSE(d.found);
  // The same blob next to a real structure seen in frames 1–4 (drifting 2 mm per frame): only the track survives,
  // even in frame 2 where the blob scores higher.
  for (int j = 1; j <= 4; ++j) frames[size_t(j)].insert(frames[size_t(j)].begin() + (j == 2 ? 1 : 0), at(-10 + 2 * j, 5.0 * j, 200));
  frames[2].front().score = 1000;
  out = track_detections(frames);
  EXPECT_FALSE(out[0].found);
  EXPECT_FALSE(out[5].found);
  for (int j = 1; j <= 4; ++j) {
    ASSERT_TRUE(out[size_t(j)].found) << "frame " << j;
    EXPECT_NEAR(out[size_t(j)].position.x() * 1e3, -10 + 2 * j, 1e-9) << "frame " << j;
  }
}

TEST(Tracking, OneMissedFrameDoesNotBreakATrackButAJumpDoes) {
  std::vector<std::vector<Detection>> frames(5, std::vector<Detection>{Detection{}});
  frames[0] = {at(0, 0)};
  frames[2] = {at(0, 10)};  // frame 1 missed: linked across the gap
  EXPECT_TRUE(track_detections(frames)[0].found);
  EXPECT_TRUE(track_detections(frames)[2].found);
  frames[2] = {at(40, 10)};  // 40 mm away: not the same structure
  EXPECT_FALSE(track_detections(frames)[0].found);
  EXPECT_FALSE(track_detections(frames)[2].found);
  frames[2] = {at(0, 10)};
  frames[0] = {Detection{}};
  frames[4] = {at(0, 20)};  // two frames apart again, but a track needs two frames: 2 and 4
  EXPECT_TRUE(track_detections(frames)[4].found);
  TrackParams strict;
  strict.max_gap = 0;
  EXPECT_FALSE(track_detections(frames, strict)[4].found);
}

TEST(OrganPrior, PutsAnOrganNearItselfAndFarFromOtherOrgans) {
  // Patients the atlas was not built from; their organ centres (ground truth, used only by this test).
  for (uint64_t seed : {0ULL, 1ULL, 2ULL, 3ULL}) {
    SimBackend sim(seed, "supine", "gallbladder", "right");
    ToolBox tools(catalog(), sim.devices(), population_atlas(), "supine");
    ASSERT_EQ(tools.run(call("execute_robot", kCapture)).status, "ok");
    ASSERT_TRUE(tools.state().body.has_value());
    const BodyFrame& body = *tools.state().body;
    const sim::Rigid B = sim.world().body_pose();
    const sim::Patient& P = sim.world().patient();
    auto centre = [&](sim::Organ o) { return B.apply(P.organ_center(o)); };
    const Atlas& A = population_atlas();
    for (const auto& [organ, o] : std::vector<std::pair<std::string, sim::Organ>>{
             {"gallbladder", sim::Organ::Gallbladder}, {"aorta", sim::Organ::Aorta}, {"kidney_right", sim::Organ::KidneyRight},
             {"spleen", sim::Organ::Spleen}, {"bladder", sim::Organ::Bladder}}) {
      const auto d = atlas_organ_distance(A, body, organ, centre(o), BreathState::Free);
      ASSERT_TRUE(d.has_value()) << organ;
      EXPECT_LT(*d * 1e3, 12.0) << organ << ", seed " << seed;
    }
    // The gallbladder is not where the right kidney or the aorta is.
    EXPECT_GT(*atlas_organ_distance(A, body, "gallbladder", centre(sim::Organ::KidneyRight), BreathState::Free) * 1e3, 30.0);
    EXPECT_GT(*atlas_organ_distance(A, body, "gallbladder", centre(sim::Organ::Aorta), BreathState::Free) * 1e3, 30.0);
    // Deep inspiration moves the liver-bound gallbladder caudally: its end-expiration centre lies farther from
    // where the atlas expects it in a held breath.
    const auto held = atlas_organ_position(A, body, "gallbladder", BreathState::Held);
    const auto free = atlas_organ_position(A, body, "gallbladder", BreathState::Free);
    ASSERT_TRUE(held && free);
    EXPECT_GT(body.to_body(*free).y() - body.to_body(*held).y(), 0.02);
  }
  EXPECT_EQ(atlas_organ_key(population_atlas(), "kidney", "left"), "kidney_left");
  EXPECT_EQ(atlas_organ_key(population_atlas(), "aorta", "midline"), "aorta");
}

TEST(Sweep, CarriesThePathOverAfterThePatientMoves) {
  // Find examinations in which the patient moves during a sweep; afterwards the trajectory must lie on the
  // skin of the moved patient (the plan from before the movement is off by the 6–14 mm shift).
  int moved = 0;
  for (uint64_t seed = 0; seed < 60 && moved < 2; ++seed) {
    SimBackend sim(seed, "supine", "aorta", "midline");
    ToolBox tools(catalog(), sim.devices(), population_atlas(), "supine");
    ASSERT_EQ(tools.run(call("execute_robot", kCapture)).status, "ok");
    ASSERT_EQ(tools.run(call("plan_trajectory", {{"organ", "aorta"}, {"side", "midline"}, {"start", "xiphoid_process"},
                                                 {"end", "umbilicus"}, {"probe_orientation", "transverse"}})).status, "ok");
    const nlohmann::json sweep = {{"target", "trajectory"}, {"purpose", "scan"}, {"speed_mm_s", 15}, {"force_n", 6}};
    for (int k = 0; k < 4; ++k) {
      const Trajectory before = tools.state().trajectory;
      const ToolResult r = tools.run(call("execute_robot", sweep));
      ASSERT_EQ(r.status, "ok") << r.observation;
      if (!r.observes.at("patient_moved").get<bool>()) continue;
      ASSERT_TRUE(r.details.value("replanned_after_movement", false)) << r.observation;
      const sim::Rigid inv = sim.world().body_pose().inverse();
      const sim::Torso& T = sim.world().patient().torso();
      const auto& wps = tools.state().trajectory.waypoints;
      ASSERT_GT(wps.size(), 10u);
      double worst_after = 0, worst_before = 0;
      for (const Waypoint& w : wps) worst_after = std::max(worst_after, std::abs(T.depth_below_skin(inv.apply(w.surface_point))));
      for (const Waypoint& w : before.waypoints)
        worst_before = std::max(worst_before, std::abs(T.depth_below_skin(inv.apply(w.surface_point))));
      EXPECT_LT(worst_after, 0.005) << "seed " << seed << " (before re-planning: " << worst_before << " m)";
      ++moved;
      break;
    }
  }
  EXPECT_GE(moved, 1) << "no examination among the seeds had a patient who moved";
}

TEST(GridCholesky, SolvesGridSystemsLikeASparseLdlt) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> expo(-5, 0);
  for (int nb : {4, 8})
    for (auto [R, C] : std::vector<std::pair<int, int>>{{1, 7}, {5, 3}, {17, 31}, {40, 23}}) {
      const int n = R * C;
      std::vector<Eigen::Triplet<double>> t;
      std::vector<double> diag(size_t(n), 1e-4);
      auto edge = [&](int a, int b) {
        const double w = std::pow(10.0, expo(rng));  // weights over five decades, like the random walk's
        t.emplace_back(std::max(a, b), std::min(a, b), -w);
        diag[size_t(a)] += w, diag[size_t(b)] += w;
      };
      for (int r = 0; r < R; ++r)
        for (int c = 0; c < C; ++c) {
          if (c + 1 < C) edge(r * C + c, r * C + c + 1);
          if (r + 1 < R) edge(r * C + c, (r + 1) * C + c);
          if (nb == 8 && r + 1 < R && c + 1 < C) edge(r * C + c, (r + 1) * C + c + 1);
          if (nb == 8 && r + 1 < R && c > 0) edge(r * C + c, (r + 1) * C + c - 1);
        }
      for (int i = 0; i < n; ++i) t.emplace_back(i, i, diag[size_t(i)]);
      Eigen::SparseMatrix<double> L(n, n);
      L.setFromTriplets(t.begin(), t.end());
      L.makeCompressed();
      Eigen::VectorXd b = Eigen::VectorXd::NullaryExpr(n, [&](Eigen::Index) { return expo(rng); });
      GridCholesky g(R, C, nb, L, 4);
      ASSERT_TRUE(g.factorize(L));
      const Eigen::VectorXd x = g.solve(b);
      const Eigen::VectorXd res = L.selfadjointView<Eigen::Lower>() * x - b;
      EXPECT_LT(res.norm() / b.norm(), 1e-10) << R << " x " << C << ", " << nb << " neighbours";
      Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>, Eigen::Lower> ref(L);
      EXPECT_LT((ref.solve(b) - x).norm() / x.norm(), 1e-8);
      // A matrix that is not positive definite is reported, not factorised.
      Eigen::SparseMatrix<double> bad = L;
      bad.coeffRef(n / 2, n / 2) = -1.0;
      EXPECT_FALSE(g.factorize(bad));
    }
}
