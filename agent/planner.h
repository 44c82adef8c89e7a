// Trajectory planning on the fused RGB-D point cloud (the plan_trajectory tool's algorithm, after
// RUSSAgent's pipeline, shared/research/us_sim_anchors.md §3): fuse views on a voxel grid, register a body
// model (torso axis by PCA, extents, cross-section), place landmarks from a population atlas, interpolate
// the path between the start and end landmarks on the body surface, project every point onto the cloud
// along the body's radial line, estimate PCA normals (3 cm neighbourhood) and orient the probe.
#pragma once

#include <cmath>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "agent/interfaces.h"

namespace russ::rt {

// One organ shape of one atlas patient: an ellipsoid in that patient's body coordinates (x left, y cranial from
// the torso's caudal end, z anterior; metres, end-expiration) and how far it follows the diaphragm.
struct AtlasShape {
  Vec3 center = Vec3::Zero();
  Mat3 axes = Mat3::Identity();  // orthonormal columns
  Vec3 radii = Vec3::Ones();
  double resp_gain = 0;
};
// One patient of the population the atlas was built from: torso size (cross-section semi-axes, length),
// diaphragm excursions, and the shapes of every organ (keyed by organ name, sided where the catalog has a side:
// "kidney_left", "common_iliac_artery_right", "gallbladder", ...).
struct AtlasPatient {
  double a = 0, b = 0, length = 0;
  double resp_free_m = 0, resp_deep_m = 0;
  std::map<std::string, std::vector<AtlasShape>> organs;
};

// Population atlas: landmark → (v, phi): v = fraction of the torso length from its caudal end, phi = angle
// around the torso cross-section (0 posterior midline, +pi/2 patient's left, pi anterior, -pi/2 right); and
// the population's organ shapes (organ_prior.h) — anatomy of people in general, never of the patient scanned.
struct Atlas {
  std::map<std::string, std::pair<double, double>> landmarks;
  std::vector<AtlasPatient> patients;
};

// Body model registered to the cloud. Axes (columns): x = patient's left, y = cranial, z = anterior.
struct BodyFrame {
  Vec3 origin = Vec3::Zero();  // on the torso axis at its caudal end
  Mat3 axes = Mat3::Identity();
  double a = 0, b = 0;         // cross-section semi-axes (left–right, anterior–posterior)
  double length = 0;
  std::string position;
  // Body coordinates (y measured from the caudal end) of a base-frame point and back.
  Vec3 to_body(const Vec3& p) const { return axes.transpose() * (p - origin); }
  Vec3 to_base(const Vec3& q) const { return origin + axes * q; }
  // Unit direction from the axis toward angle phi of the cross-section.
  Vec3 radial(double phi) const;
  double phi_of(const Vec3& p) const;  // angle of a base-frame point
};

// Averages the points of every 5 mm voxel (the views overlap; this also thins the cloud).
PointCloud fuse_views(const std::vector<PointCloud>& views, double voxel_m = 0.005);
// Registers the torso; `position` is what the runtime knows about the patient's position. Throws
// russ::Error when the cloud holds no body (e.g. nothing captured above the bed).
BodyFrame register_body(const PointCloud& cloud, const std::string& position, double bed_z = 0.0);

struct SurfaceHit {
  Vec3 point, normal;  // normal points out of the body
};
// Where the radial line at (y, phi) meets the cloud (outermost points within 9 mm of it); nullopt when no
// point is close — the surface there was not seen (e.g. it lies against the bed).
std::optional<SurfaceHit> project_radial(const PointCloud& cloud, const BodyFrame& body, double y, double phi);
// PCA normal of the cloud around p (neighbours within `radius`), oriented away from the body axis.
Vec3 pca_normal(const PointCloud& cloud, const BodyFrame& body, const Vec3& p, double radius = 0.03);

struct PlanRequest {
  std::string organ, side, start, end, orientation;  // catalog values
};

struct PathNode {
  double y = 0, phi = 0;  // body coordinates of the path node (the plan is re-projected from these)
};

// A landmark that lies against the bed is moved to the nearest reachable point and the probe angled 18° back
// toward where it lies: the body angles (phi) of the landmark and of the point used; NaN when nothing was moved.
struct ProbeAim {
  double landmark_phi = std::nan("");
  double used_phi = std::nan("");
  bool active() const { return !std::isnan(landmark_phi); }
};

struct Plan {
  bool ok = false;
  ProbeAim aim;
  std::string message;               // why not, or notes (landmark moved to a reachable point)
  std::vector<PathNode> nodes;
  Trajectory trajectory;
  std::vector<std::string> notes;
};

// Builds the path between the atlas landmarks, projected and oriented.
Plan plan_path(const PointCloud& cloud, const BodyFrame& body, const Atlas& atlas, const PlanRequest& req,
               double spacing_m = 0.005);
// Re-projects a path given by its nodes (after a refinement shift) and orients it again.
Plan project_nodes(const PointCloud& cloud, const BodyFrame& body, const std::vector<PathNode>& nodes,
                   const std::string& orientation);
// Tilts every waypoint's probe 18° toward the aimed landmark (no-op when aim is inactive).
void aim_probe(Plan& plan, const BodyFrame& body, const ProbeAim& aim);
// Probe pose at a surface point with outward normal n for an imaging plane orientation.
Pose probe_pose(const BodyFrame& body, const Vec3& point, const Vec3& normal, const std::string& orientation,
                const Vec3& travel);

}  // namespace russ::rt
