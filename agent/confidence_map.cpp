// Random-walk confidence map (Karamalis 2012) with a grid multifrontal Cholesky; see confidence_map.h.
#include "agent/confidence_map.h"

#include <algorithm>
#include <cmath>
#include <memory>

#include <Eigen/Sparse>
#include <Eigen/SparseCholesky>

#include "common/error.h"
#include "agent/grid_cholesky.h"

namespace russ::rt {

namespace {

using SpMat = Eigen::SparseMatrix<double>;

// Everything that only depends on the grid size: the edge list (vertical first, then horizontal and, with
// 8 neighbours, diagonal), the CSC pattern of the lower triangle over the unknowns, where each edge's and each diagonal's
// value lives in it, and the solver with its symbolic analysis.
struct GridSystem {
  int lines = -1, samples = -1, neighbours = 4;
  std::vector<int> ea, eb;  // edge endpoints (pixel ids: line * samples + sample)
  size_t n_vertical = 0;
  std::vector<int> edge_slot;  // index into the value array of the edge's off-diagonal entry, -1 if none
  std::vector<int> diag_slot;  // per unknown
  SpMat L;
  std::unique_ptr<GridCholesky> chol;
  std::unique_ptr<Eigen::SimplicialLDLT<SpMat>> ldlt;  // reference solver
};

int unknown_of(int node, int S) {
  const int k = node % S;
  return (k == 0 || k == S - 1) ? -1 : (node / S) * (S - 2) + (k - 1);
}

GridSystem& grid_system(int N, int S, int neighbours) {
  static thread_local GridSystem g;
  if (g.lines == N && g.samples == S && g.neighbours == neighbours) return g;
  g = GridSystem{};
  g.lines = N, g.samples = S, g.neighbours = neighbours;
  auto id = [S](int i, int k) { return i * S + k; };
  for (int i = 0; i < N; ++i)
    for (int k = 0; k + 1 < S; ++k) g.ea.push_back(id(i, k)), g.eb.push_back(id(i, k + 1));
  g.n_vertical = g.ea.size();
  for (int i = 0; i + 1 < N; ++i)
    for (int k = 0; k < S; ++k) {
      g.ea.push_back(id(i, k)), g.eb.push_back(id(i + 1, k));
      if (neighbours == 8 && k + 1 < S) g.ea.push_back(id(i, k)), g.eb.push_back(id(i + 1, k + 1));
      if (neighbours == 8 && k > 0) g.ea.push_back(id(i, k)), g.eb.push_back(id(i + 1, k - 1));
    }
  const int n = N * (S - 2);
  std::vector<Eigen::Triplet<double>> trip;
  for (size_t e = 0; e < g.ea.size(); ++e) {
    const int ua = unknown_of(g.ea[e], S), ub = unknown_of(g.eb[e], S);
    if (ua >= 0 && ub >= 0) trip.emplace_back(std::max(ua, ub), std::min(ua, ub), 1.0);
  }
  for (int u = 0; u < n; ++u) trip.emplace_back(u, u, 1.0);
  g.L.resize(n, n);
  g.L.setFromTriplets(trip.begin(), trip.end());
  g.L.makeCompressed();
  auto slot = [&](int row, int col) {
    const int* rows = g.L.innerIndexPtr();
    const int b0 = g.L.outerIndexPtr()[col], b1 = g.L.outerIndexPtr()[col + 1];
    return int(std::lower_bound(rows + b0, rows + b1, row) - rows);
  };
  g.edge_slot.assign(g.ea.size(), -1);
  for (size_t e = 0; e < g.ea.size(); ++e) {
    const int ua = unknown_of(g.ea[e], S), ub = unknown_of(g.eb[e], S);
    if (ua >= 0 && ub >= 0) g.edge_slot[e] = slot(std::max(ua, ub), std::min(ua, ub));
  }
  g.diag_slot.resize(n);
  for (int u = 0; u < n; ++u) g.diag_slot[u] = slot(u, u);
  return g;
}

}  // namespace

ConfidenceMap confidence_map(const std::vector<float>& image, int N, int S, const ConfidenceParams& prm) {
  if (N < 2 || S < 3 || image.size() != size_t(N) * S)
    fail("confidence_map: image of " + std::to_string(image.size()) + " values does not match " + std::to_string(N) +
             " lines × " + std::to_string(S) + " samples",
         "pass a line-major pre-scan image with at least 3 samples per line");
  if (prm.neighbours != 4 && prm.neighbours != 8)
    fail("confidence_map: neighbours must be 4 or 8, not " + std::to_string(prm.neighbours));
  GridSystem& g = grid_system(N, S, prm.neighbours);
  // Normalise and weight by depth.
  const float lo = *std::min_element(image.begin(), image.end()), hi = *std::max_element(image.begin(), image.end());
  const double scale = 1.0 / (double(hi - lo) + 1e-12);
  std::vector<double> c(image.size()), att(S);
  for (int k = 0; k < S; ++k) att[k] = 1.0 - std::exp(-prm.alpha * double(k) / (S - 1));
  for (int i = 0; i < N; ++i)
    for (int k = 0; k < S; ++k) c[size_t(i) * S + k] = (image[size_t(i) * S + k] - lo) * scale * att[k];
  // Edge values s = |c_a − c_b|, normalised, +γ off-vertical, normalised again; w = e^{−βs} + ε.
  const size_t E = g.ea.size();
  std::vector<double> s(E);
  double smin = 1e300, smax = -1e300;
  for (size_t e = 0; e < E; ++e) {
    s[e] = std::abs(c[g.ea[e]] - c[g.eb[e]]);
    smin = std::min(smin, s[e]), smax = std::max(smax, s[e]);
  }
  double r = 1.0 / (smax - smin + 1e-12), nmin = 1e300, nmax = -1e300;
  for (size_t e = 0; e < E; ++e) {
    s[e] = (s[e] - smin) * r + (e >= g.n_vertical ? prm.gamma : 0.0);
    nmin = std::min(nmin, s[e]), nmax = std::max(nmax, s[e]);
  }
  r = 1.0 / (nmax - nmin + 1e-12);

  // Sinks: the bottom row (Karamalis) plus, as MONAI's sink_mode="mask" allows, the signal-free pixels
  // connected to the bottom row through signal-free pixels — acoustic shadows and uncoupled scanlines, not
  // enclosed anechoic fluid (a gallbladder is surrounded by tissue and stays unknown).
  std::vector<uint8_t> sink(size_t(N) * S, 0);
  {
    std::vector<int> stack;
    for (int i = 0; i < N; ++i) sink[size_t(i) * S + S - 1] = 1, stack.push_back(i * S + S - 1);
    while (!stack.empty()) {
      const int node = stack.back();
      stack.pop_back();
      const int i = node / S, k = node % S;
      const int nb[4][2] = {{i, k - 1}, {i - 1, k}, {i + 1, k}, {i, k + 1}};
      for (const auto& q : nb) {
        if (q[0] < 0 || q[0] >= N || q[1] < 1 || q[1] >= S) continue;
        const int m = q[0] * S + q[1];
        if (sink[m] || (image[m] - lo) * scale > prm.noise_floor) continue;
        sink[m] = 1;
        stack.push_back(m);
      }
    }
  }
  // Dirichlet system over samples 1 … S-2 of every line: a sink among them is pinned to 0 by a unit row, so
  // the pattern (and the symbolic analysis) never changes. Sources (sample 0) have x = 1.
  const int rows = S - 2, n = N * rows;
  double* val = g.L.valuePtr();
  std::fill(val, val + g.L.nonZeros(), 0.0);
  Eigen::VectorXd diag = Eigen::VectorXd::Zero(n), b = Eigen::VectorXd::Zero(n);
  for (size_t e = 0; e < E; ++e) {
    const double w = std::exp(-prm.beta * (s[e] - nmin) * r) + 1e-5;
    const int a = g.ea[e], bb = g.eb[e];
    const int ua = unknown_of(a, S), ub = unknown_of(bb, S);
    const bool sa = sink[a], sb = sink[bb];
    if (ua >= 0 && !sa) diag[ua] += w;
    if (ub >= 0 && !sb) diag[ub] += w;
    if (g.edge_slot[e] >= 0) {
      if (!sa && !sb) val[g.edge_slot[e]] = -w;
    } else if (ua >= 0 && !sa && bb % S == 0) {
      b[ua] += w;
    } else if (ub >= 0 && !sb && a % S == 0) {
      b[ub] += w;
    }
  }
  for (int i = 0; i < N; ++i)
    for (int k = 1; k < S - 1; ++k)
      if (sink[size_t(i) * S + k]) diag[i * rows + k - 1] = 1.0, b[i * rows + k - 1] = 0.0;
  for (int u = 0; u < n; ++u) val[g.diag_slot[u]] = diag[u];

  Eigen::VectorXd x;
  if (prm.reference_solver) {
    if (!g.ldlt) {
      g.ldlt = std::make_unique<Eigen::SimplicialLDLT<SpMat>>();
      g.ldlt->analyzePattern(g.L);
    }
    g.ldlt->factorize(g.L);
    if (g.ldlt->info() != Eigen::Success)
      fail("confidence_map: the random-walk Laplacian could not be factorised", "check the image for NaN values");
    x = g.ldlt->solve(b);
  } else {
    if (!g.chol) g.chol = std::make_unique<GridCholesky>(N, rows, prm.neighbours, g.L);
    if (!g.chol->factorize(g.L))
      fail("confidence_map: the random-walk Laplacian could not be factorised", "check the image for NaN values");
    x = g.chol->solve(b);
  }

  ConfidenceMap m;
  m.lines = N, m.samples = S;
  m.value.assign(size_t(N) * S, 0.f);
  for (int i = 0; i < N; ++i) {
    m.value[size_t(i) * S] = 1.f;
    for (int k = 1; k < S - 1; ++k) m.value[size_t(i) * S + k] = float(std::clamp(x[i * rows + k - 1], 0.0, 1.0));
  }
  const Eigen::VectorXd Lx = g.L.selfadjointView<Eigen::Lower>() * x;
  m.residual = (Lx - b).norm() / std::max(1e-30, b.norm());
  return m;
}

ContactMetrics contact_metrics(const ConfidenceMap& m, double fov_rad, double depth_m) {
  ContactMetrics r;
  // Window 1–5 cm below the face: below the ring-down of an uncoupled element, above most deep shadows.
  const int N = m.lines, k0 = std::min(m.samples - 1, int(std::round(0.01 / depth_m * m.samples)));
  const int k1 = std::max(k0 + 1, std::min(m.samples, int(std::round(0.05 / depth_m * m.samples))));
  double sum = 0, wsum = 0, asum = 0;
  int coupled = 0;
  r.line_near_field.resize(N);
  for (int i = 0; i < N; ++i) {
    double nf = 0;
    for (int k = k0; k < k1; ++k) nf += m.at(i, k);
    nf /= (k1 - k0);
    r.line_near_field[i] = nf;
    if (nf > 0.5) ++coupled;
    sum += nf;
    const double th = (double(i) / (N - 1) - 0.5) * fov_rad;
    asum += th * nf;
    wsum += nf;
  }
  r.mean_confidence = sum / N;
  r.coupled_fraction = double(coupled) / N;
  r.barycentre_rad = wsum > 0 ? asum / wsum : 0;
  return r;
}

}  // namespace russ::rt
