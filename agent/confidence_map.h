// Ultrasound confidence map by random walks (Karamalis et al., MedIA 2012): per-pixel probability that a
// random walker starting there reaches the transducer row before the bottom row, on the pre-scan grid.
// Graph, weights and defaults follow the reference code as documented in shared/research/us_sim_anchors.md
// §1.2–1.4: intensities normalised and depth-weighted c = I·(1 − e^{−α d}), s = |c_i − c_j| normalised,
// +γ on the non-vertical edges, renormalised, w = e^{−β s} + 1e−5; Dirichlet problem L_U x_U = −B^T x_M
// solved exactly by a nested-dissection multifrontal Cholesky on the grid (grid_cholesky.h; tree and assembly maps cached per grid size). Also the contact metrics the adjust_contact tool reports.
#pragma once

#include <cstddef>
#include <vector>

namespace russ::rt {

struct ConfidenceParams {
  double alpha = 2.0;
  double beta = 90.0;
  double gamma = 0.05;
  double noise_floor = 0.04;  // normalised intensity at or below which a pixel carries no signal
  // 4: horizontal + vertical edges, γ on the horizontal ones (Karamalis' C++ RandomWalksLib); 8: adds the
  // diagonals with γ (MATLAB/MONAI). The 4-neighbour system factorises ≈3× faster.
  int neighbours = 4;
  // Solve with Eigen's SimplicialLDLT (AMD ordering) instead of the grid multifrontal Cholesky: the same system,
  // ≈ 2× slower; kept as the reference for the bench and the tests.
  bool reference_solver = false;
};

struct ConfidenceMap {
  int lines = 0, samples = 0;
  std::vector<float> value;   // line-major like the frames, in [0, 1]
  double residual = 0;        // ‖L_U x − b‖ / ‖b‖ of the solve
  float at(int line, int sample) const { return value[std::size_t(line) * samples + sample]; }
};

// `image` is line-major (lines × samples), any non-negative scale.
ConfidenceMap confidence_map(const std::vector<float>& image, int lines, int samples, const ConfidenceParams& p = {});

struct ContactMetrics {
  double mean_confidence = 0;      // mean over scanlines of the near-field (1–5 cm below the face) confidence
  double coupled_fraction = 0;     // scanlines whose near-field confidence exceeds 0.5
  double barycentre_rad = 0;       // near-field-confidence-weighted scanline angle (Chatelain et al. 2017)
  std::vector<double> line_near_field;  // per scanline mean confidence 1–5 cm below the face
};
ContactMetrics contact_metrics(const ConfidenceMap& m, double fov_rad, double depth_m);

}  // namespace russ::rt
