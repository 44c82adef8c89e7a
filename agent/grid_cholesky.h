// GridCholesky — sparse Cholesky for symmetric positive definite systems on a 2-D grid (4- or 8-neighbour
// stencil), by nested dissection and a multifrontal factorisation with dense kernels: the grid is cut in half by
// a line of unknowns (a separator) along its longer side, recursively, down to small leaf blocks; each tree node
// is a dense frontal matrix (its own unknowns plus the ancestor separators they touch) that is partially
// factorised (LLᵀ of the node's block, triangular solve, Schur-complement update by a dense rank-k product) and
// hands its update to the parent. The ordering is the classic one for grids (George 1973): O(n^1.5) flops, and
// unlike a simplicial column-by-column factorisation most of them run in cache-blocked dense products.
// Used for the random-walk confidence map (128 × 254 unknowns). Analysis (tree, front index sets, assembly
// maps) depends only on the grid and the stencil and is done once; factorise/solve per matrix.
#pragma once

#include <vector>

#include <Eigen/Dense>
#include <Eigen/Sparse>

namespace russ::rt {

class GridCholesky {
 public:
  using SpMat = Eigen::SparseMatrix<double>;  // column-major

  // Unknown (r, c) has index r * cols + c. `lower` is the lower triangle (row ≥ col, CSC, compressed) of the
  // matrices to be factorised; its pattern must stay within the stencil and be the same for every factorise().
  GridCholesky(int rows, int cols, int neighbours, const SpMat& lower, int leaf_size = 16);

  // Numerical factorisation of a matrix with the analysed pattern (values in `lower.valuePtr()` order).
  // Returns false if the matrix is not positive definite.
  bool factorize(const SpMat& lower);
  Eigen::VectorXd solve(const Eigen::VectorXd& b) const;

  int nodes() const { return int(nodes_.size()); }
  double factor_flops() const;  // multiply–adds of one factorisation (for the bench's record)

 private:
  struct Node {
    int parent = -1;
    std::vector<int> children;
    std::vector<int> vars;        // front variables: pivots first, then the boundary (ancestor unknowns)
    int pivots = 0;
    std::vector<int> child_map;   // per child, concatenated: position in this front of each child boundary var
    std::vector<int> child_map_offset;
    std::vector<int> assemble_value, assemble_row, assemble_col;  // A entries assembled here (front positions)
    Eigen::MatrixXd front;        // after factorize: columns [0, pivots) hold L11 and L21
    int first = 0;                // position of the first pivot in elimination order
    std::vector<int> boundary_pos;  // elimination-order positions of the boundary variables
  };
  int build(int r0, int r1, int c0, int c1, int parent);

  int rows_, cols_, neighbours_, leaf_;
  std::vector<Node> nodes_;       // children before parents (postorder)
  std::vector<int> perm_;         // unknown → position in elimination order
  Eigen::Index nnz_ = 0, max_boundary_ = 0;
};

}  // namespace russ::rt
