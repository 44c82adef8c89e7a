// Organ segmentation in a B-mode frame by image processing (no ground truth): speckle smoothing, an
// organ-specific echogenicity band (anechoic fluid, hypoechoic cortex or gut wall, mid-grey parenchyma,
// bright fat planes, bright bone surface with a shadow beneath), exclusion of regions without signal (air
// gaps, acoustic shadows), morphological opening/closing, connected components, and the component whose
// size and depth fit the organ. Also the per-frame shadow fraction. Works on the pre-scan grid; positions
// are converted with the fan geometry.
#pragma once

#include <string>

#include "runtime/interfaces.h"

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
};

Detection segment_organ(const UltrasoundFrame& frame, const std::string& organ);

}  // namespace russ::rt
