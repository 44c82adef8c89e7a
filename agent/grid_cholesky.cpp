// Nested-dissection multifrontal Cholesky on a 2-D grid (see grid_cholesky.h).
#include "agent/grid_cholesky.h"

#include <algorithm>
#include <array>
#include <set>

#include "common/error.h"

namespace russ::rt {

GridCholesky::GridCholesky(int rows, int cols, int neighbours, const SpMat& lower, int leaf_size)
    : rows_(rows), cols_(cols), neighbours_(neighbours), leaf_(std::max(4, leaf_size)) {
  const int n = rows * cols;
  if (lower.rows() != n || lower.cols() != n)
    fail("GridCholesky: a " + std::to_string(lower.rows()) + " × " + std::to_string(lower.cols()) +
         " matrix does not fit a grid of " + std::to_string(rows) + " × " + std::to_string(cols) + " unknowns");
  if (!lower.isCompressed()) fail("GridCholesky: the matrix must be compressed");
  nnz_ = lower.nonZeros();
  build(0, rows, 0, cols, -1);
  // Which node eliminates each unknown, and front positions for the children's updates.
  std::vector<int> owner(size_t(n), -1), where(size_t(n), -1);
  for (size_t id = 0; id < nodes_.size(); ++id)
    for (int k = 0; k < nodes_[id].pivots; ++k) owner[size_t(nodes_[id].vars[size_t(k)])] = int(id);
  for (int v = 0; v < n; ++v)
    if (owner[size_t(v)] < 0) fail("GridCholesky: unknown " + std::to_string(v) + " is in no front");
  // Elimination order: the nodes' pivots one node after the other, so a node's pivots are contiguous in the
  // permuted solution vector.
  perm_.assign(size_t(n), -1);
  int next = 0;
  for (Node& nd : nodes_) {
    nd.first = next;
    for (int k = 0; k < nd.pivots; ++k) perm_[size_t(nd.vars[size_t(k)])] = next++;
  }
  for (Node& nd : nodes_) {
    for (size_t k = size_t(nd.pivots); k < nd.vars.size(); ++k) nd.boundary_pos.push_back(perm_[size_t(nd.vars[k])]);
    max_boundary_ = std::max(max_boundary_, Eigen::Index(nd.boundary_pos.size()));
  }
  // Entries of A, grouped by the node that eliminates the earlier of their two unknowns (children come
  // before parents, so that is the smaller node id; the other unknown is a pivot or a boundary variable there).
  std::vector<std::vector<std::array<int, 3>>> entries(nodes_.size());
  for (int j = 0; j < n; ++j)
    for (SpMat::InnerIterator it(lower, j); it; ++it) {
      const int i = int(it.row());
      const int node = std::min(owner[size_t(i)], owner[size_t(j)]);
      entries[size_t(node)].push_back({int(&it.value() - lower.valuePtr()), i, j});
    }
  for (size_t id = 0; id < nodes_.size(); ++id) {
    Node& nd = nodes_[id];
    for (size_t k = 0; k < nd.vars.size(); ++k) where[size_t(nd.vars[k])] = int(k);
    for (const auto& [val, i, j] : entries[id]) {
      const int pi = where[size_t(i)], pj = where[size_t(j)];
      if (pi < 0 || pj < 0) fail("GridCholesky: the matrix has an entry outside the grid stencil");
      nd.assemble_value.push_back(val);
      nd.assemble_row.push_back(std::max(pi, pj));
      nd.assemble_col.push_back(std::min(pi, pj));
    }
    for (int ch : nd.children) {
      const Node& c = nodes_[size_t(ch)];
      nd.child_map_offset.push_back(int(nd.child_map.size()));
      for (size_t k = size_t(c.pivots); k < c.vars.size(); ++k) {
        const int p = where[size_t(c.vars[k])];
        if (p < 0) fail("GridCholesky: a child's boundary variable is not in its parent's front");
        nd.child_map.push_back(p);
      }
    }
    for (int v : nd.vars) where[size_t(v)] = -1;
    nd.front.resize(Eigen::Index(nd.vars.size()), Eigen::Index(nd.vars.size()));
  }
}

int GridCholesky::build(int r0, int r1, int c0, int c1, int parent) {
  (void)parent;
  const int h = r1 - r0, w = c1 - c0;
  Node nd;
  std::vector<int> kids;
  if (h * w <= leaf_ || (h <= 2 && w <= 2)) {
    for (int r = r0; r < r1; ++r)
      for (int c = c0; c < c1; ++c) nd.vars.push_back(r * cols_ + c);
  } else if (w >= h) {
    const int cm = c0 + w / 2;
    if (cm > c0) kids.push_back(build(r0, r1, c0, cm, -1));
    if (cm + 1 < c1) kids.push_back(build(r0, r1, cm + 1, c1, -1));
    for (int r = r0; r < r1; ++r) nd.vars.push_back(r * cols_ + cm);
  } else {
    const int rm = r0 + h / 2;
    if (rm > r0) kids.push_back(build(r0, rm, c0, c1, -1));
    if (rm + 1 < r1) kids.push_back(build(rm + 1, r1, c0, c1, -1));
    for (int c = c0; c < c1; ++c) nd.vars.push_back(rm * cols_ + c);
  }
  nd.pivots = int(nd.vars.size());
  // Boundary: grid unknowns outside the rectangle that the stencil connects to it (all eliminated later, in
  // ancestor separators).
  std::set<int> boundary;
  auto visit = [&](int r, int c) {
    for (int dr = -1; dr <= 1; ++dr)
      for (int dc = -1; dc <= 1; ++dc) {
        if ((dr == 0) == (dc == 0) && !(neighbours_ == 8 && dr != 0 && dc != 0)) continue;
        const int rr = r + dr, cc = c + dc;
        if (rr < 0 || rr >= rows_ || cc < 0 || cc >= cols_) continue;
        if (rr >= r0 && rr < r1 && cc >= c0 && cc < c1) continue;
        boundary.insert(rr * cols_ + cc);
      }
  };
  for (int r = r0; r < r1; ++r) visit(r, c0), visit(r, c1 - 1);
  for (int c = c0; c < c1; ++c) visit(r0, c), visit(r1 - 1, c);
  nd.vars.insert(nd.vars.end(), boundary.begin(), boundary.end());
  nd.children = kids;
  const int id = int(nodes_.size());
  for (int k : kids) nodes_[size_t(k)].parent = id;
  nodes_.push_back(std::move(nd));
  return id;
}

bool GridCholesky::factorize(const SpMat& lower) {
  if (lower.nonZeros() != nnz_) fail("GridCholesky: the matrix's pattern differs from the analysed one");
  const double* a = lower.valuePtr();
  for (Node& nd : nodes_) {
    Eigen::MatrixXd& F = nd.front;
    const Eigen::Index m = F.rows(), p = nd.pivots, b = m - p;
    for (Eigen::Index c = 0; c < m; ++c) F.col(c).tail(m - c).setZero();  // lower triangle only
    for (size_t k = 0; k < nd.assemble_value.size(); ++k)
      F(nd.assemble_row[k], nd.assemble_col[k]) += a[nd.assemble_value[k]];
    for (size_t ci = 0; ci < nd.children.size(); ++ci) {
      const Node& c = nodes_[size_t(nd.children[ci])];
      const Eigen::Index cp = c.pivots, cb = c.front.rows() - cp;
      const int* map = nd.child_map.data() + nd.child_map_offset[ci];
      for (Eigen::Index y = 0; y < cb; ++y)
        for (Eigen::Index x = y; x < cb; ++x) {
          const int r = map[x], s = map[y];
          F(std::max(r, s), std::min(r, s)) += c.front(cp + x, cp + y);
        }
    }
    Eigen::Ref<Eigen::MatrixXd> F11 = F.topLeftCorner(p, p);
    Eigen::LLT<Eigen::Ref<Eigen::MatrixXd>> llt(F11);  // in place: L11 in the lower triangle
    if (llt.info() != Eigen::Success) return false;
    if (b > 0) {
      auto F21 = F.bottomLeftCorner(b, p);
      F11.triangularView<Eigen::Lower>().transpose().solveInPlace<Eigen::OnTheRight>(F21);  // L21 = F21 L11⁻ᵀ
      F.bottomRightCorner(b, b).selfadjointView<Eigen::Lower>().rankUpdate(F21, -1.0);     // update for the parent
    }
  }
  return true;
}

Eigen::VectorXd GridCholesky::solve(const Eigen::VectorXd& rhs) const {
  // Plain column loops: most fronts are small, where the per-call overhead of dense kernels would dominate.
  const Eigen::Index n = rhs.size();
  Eigen::VectorXd x(n), tmp(max_boundary_);
  for (Eigen::Index v = 0; v < n; ++v) x[perm_[size_t(v)]] = rhs[v];
  double* xs = x.data();
  double* t = tmp.data();
  for (const Node& nd : nodes_) {  // forward: L y = b
    const Eigen::Index m = nd.front.rows(), p = nd.pivots, b = m - p;
    double* xp = xs + nd.first;
    const double* L = nd.front.data();
    std::fill(t, t + b, 0.0);
    for (Eigen::Index j = 0; j < p; ++j) {
      const double* col = L + j * m;
      const double v = xp[j] /= col[j];
      for (Eigen::Index i = j + 1; i < p; ++i) xp[i] -= col[i] * v;
      for (Eigen::Index k = 0; k < b; ++k) t[k] += col[p + k] * v;
    }
    for (Eigen::Index k = 0; k < b; ++k) xs[nd.boundary_pos[size_t(k)]] -= t[k];
  }
  for (auto it = nodes_.rbegin(); it != nodes_.rend(); ++it) {  // backward: Lᵀ x = y
    const Node& nd = *it;
    const Eigen::Index m = nd.front.rows(), p = nd.pivots, b = m - p;
    double* xp = xs + nd.first;
    const double* L = nd.front.data();
    for (Eigen::Index k = 0; k < b; ++k) t[k] = xs[nd.boundary_pos[size_t(k)]];
    for (Eigen::Index j = p - 1; j >= 0; --j) {
      const double* col = L + j * m;
      double v = xp[j];
      for (Eigen::Index i = j + 1; i < p; ++i) v -= col[i] * xp[i];
      for (Eigen::Index k = 0; k < b; ++k) v -= col[p + k] * t[k];
      xp[j] = v / col[j];
    }
  }
  Eigen::VectorXd out(n);
  for (Eigen::Index v = 0; v < n; ++v) out[v] = x[perm_[size_t(v)]];
  return out;
}

double GridCholesky::factor_flops() const {
  double f = 0;
  for (const Node& nd : nodes_) {
    const double p = nd.pivots, b = double(nd.vars.size()) - p;
    f += p * p * p / 6 + p * p * b / 2 + p * b * b / 2;  // LLᵀ, triangular solve, symmetric rank-p update
  }
  return f;
}

}  // namespace russ::rt
