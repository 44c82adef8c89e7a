// RGB-D camera of the virtual room (Azure-Kinect-like NFOV: 75°×65°, depth noise growing with range, a few
// dropouts): renders the patient's body surface and the bed seen from a camera pose. Returns the depth
// image and the valid points in the camera frame — the caller (runtime backend) maps them to the robot base
// with the pose it believes the camera has.
#pragma once

#include <vector>

#include "sim/geometry.h"
#include "sim/world.h"

namespace russ::sim {

struct CameraSpec {
  int width = 128, height = 104;
  double hfov_rad = 75.0 * 3.14159265358979 / 180.0;
  double vfov_rad = 65.0 * 3.14159265358979 / 180.0;
  double min_range_m = 0.25, max_range_m = 2.5;
  double noise_m = 0.0012;        // depth noise σ at 1 m (grows with range²)
  double dropout = 0.01;
};

struct DepthImage {
  CameraSpec spec;
  std::vector<float> depth;       // metres along the optical axis, 0 = no return
  std::vector<Vec3> points;       // valid points, camera frame (x right, y down, z forward)
};

// Camera pose convention: columns of R = camera x (right), y (down), z (optical axis) in the world.
DepthImage capture_depth(const World& world, const Rigid& camera_pose, const CameraSpec& spec, uint64_t noise_seed);

}  // namespace russ::sim
