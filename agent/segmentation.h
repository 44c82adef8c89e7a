// Organ segmentation in a B-mode frame by image processing (no ground truth): speckle smoothing, an
// organ-specific echogenicity band (anechoic fluid, hypoechoic cortex or gut wall, mid-grey parenchyma,
// bright fat planes, bright bone surface with a shadow beneath), exclusion of regions without signal (air
// gaps, acoustic shadows), morphological opening/closing, connected components, and the component whose
// size and depth fit the organ. Also the per-frame shadow fraction. Works on the pre-scan grid; positions
// are converted with the fan geometry.
#pragma once

#include <string>
#include <vector>

#include "agent/interfaces.h"

namespace russ::rt {

struct OrganAppearance {
  double lo = 0, hi = 1;            // smoothed display-value band
  double min_area_mm2 = 0, max_area_mm2 = 1e9;
  double min_depth_mm = 0, max_depth_mm = 1e9;
  bool bone = false;                // bright surface with a shadow beneath
  bool anechoic = false;            // must have tissue beneath (fluid, not shadow)
  bool fill_holes = false;          // kidney: the bright sinus is part of the organ
  double max_thickness_mm = 1e9;    // vessels are tubes: no wider than this in any direction
  bool off_spine = false;           // reject fluid lying on a bone surface (the aorta and IVC on the vertebrae)
  // Share of a component's raw samples at the noise floor (no echo). Fluid has no scatterers: nearly all of
  // it is at the floor, while hypoechoic solids (costal cartilage, gut wall) keep low-level speckle; a
  // hypoechoic target whose component is mostly echo-free is an acoustic shadow or the blurred rim of a
  // fluid lumen, not the tissue.
  double min_noise_fraction = 0, max_noise_fraction = 1;
  // Speckle smoothing box (scanlines × samples) before thresholding. It must stay below the target's
  // section: a 7 mm appendix smoothed over 5 × 9 (≈ 5 × 6 mm at 6 cm) blends into the brighter fat and
  // bowel around it and falls out of its band.
  int smooth_lines = 5, smooth_samples = 9;
  // Bowel (gut wall): a section's centre is its wall or its echogenic content. A ring of hypoechoic samples
  // around an echo-free centre is the blurred wall of a vessel or another fluid lumen.
  bool echogenic_centre = false;
  // Kidney: smallest mean step in smoothed display value across the component's border, outside minus
  // inside (0: not checked). A kidney section is outlined by its echogenic perirenal fat, 18 dB brighter
  // than the cortex; a hypoechoic stretch of body-wall muscle or attenuated viscera is set off from its
  // surroundings only by soft-tissue differences of 5–7 dB, or by none where its edge is just the band's
  // threshold crossing a slow gradient.
  double min_border_contrast = 0;
};
// Appearance prior of a catalog organ; throws russ::Error for an unknown one.
OrganAppearance organ_appearance(const std::string& organ);

struct Detection {
  bool found = false;
  double area_mm2 = 0;
  double lateral_mm = 0;            // centroid, + toward the frame's x axis
  double depth_mm = 0;              // centroid below the probe face
  double shadowed_fraction = 0;     // scanlines ending in an acoustic shadow or without signal
  Vec3 position = Vec3::Zero();     // centroid in the base frame
  int line = -1, sample = -1;       // centroid on the pre-scan grid (diagnostics)
  double score = 0;                 // ranking among a frame's candidates: large, then central
  double prior_mm = -1;             // distance to where the population atlas puts the organ (-1: not checked)
  double noise_fraction = 0;        // share of the component's raw samples at the noise floor (no echo at all)
  double border_contrast = 0;       // mean step across the measurable border (when min_border_contrast is set)
};

// Every component of the frame that fits the organ's appearance, best score first; one not-found detection
// (carrying the shadowed fraction) when none fits.
std::vector<Detection> segment_candidates(const UltrasoundFrame& frame, const std::string& organ);
// The best candidate of the frame (or a not-found detection).
Detection segment_organ(const UltrasoundFrame& frame, const std::string& organ);

// A real organ or vessel is a track through a sweep: it appears again at nearly the same place in the
// neighbouring frames (frames a few millimetres apart). Speckle blobs and partial-volume artefacts do not.
struct TrackParams {
  double link_m = 0.012;  // largest centroid jump between frames of one track
  int max_gap = 1;        // frames a track may skip
  int min_frames = 2;     // frames a track must span to count
};
// Per frame of a sweep, the best candidate that belongs to a track spanning at least min_frames frames (a
// not-found detection where none does). `frames[j]`: frame j's candidates, best first (segment_candidates).
std::vector<Detection> track_detections(const std::vector<std::vector<Detection>>& frames, const TrackParams& p = {});

}  // namespace russ::rt
