// Point-cloud trajectory planner (see planner.h).
#include "agent/planner.h"

#include <algorithm>
#include <cmath>
#include <unordered_map>

#include "common/error.h"

namespace russ::rt {

namespace {
constexpr double kPi = 3.14159265358979323846;

double percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  const size_t i = std::min(v.size() - 1, size_t(q * (v.size() - 1)));
  std::nth_element(v.begin(), v.begin() + i, v.end());
  return v[i];
}

double wrap(double a) {
  while (a > kPi) a -= 2 * kPi;
  while (a < -kPi) a += 2 * kPi;
  return a;
}
}  // namespace

double Trajectory::length_m() const {
  double L = 0;
  for (size_t i = 1; i < waypoints.size(); ++i) L += (waypoints[i].surface_point - waypoints[i - 1].surface_point).norm();
  return L;
}

Vec3 UltrasoundFrame::position(int line, double sample) const {
  const double th = line_angle(line);
  const Vec3 x = probe_pose.R.col(0), z = probe_pose.R.col(2);
  const Vec3 c = probe_pose.p - radius_m * z;
  return c + (std::sin(th) * x + std::cos(th) * z) * (radius_m + (sample + 0.5) * depth_m / samples);
}

Vec3 BodyFrame::radial(double phi) const {
  return (axes.col(0) * (a * std::sin(phi)) + axes.col(2) * (-b * std::cos(phi))).normalized();
}

double BodyFrame::phi_of(const Vec3& p) const {
  const Vec3 q = to_body(p);
  return std::atan2(q.x() / a, -q.z() / b);
}

PointCloud fuse_views(const std::vector<PointCloud>& views, double voxel) {
  struct Acc {
    Vec3 sum = Vec3::Zero();
    int n = 0;
  };
  std::unordered_map<int64_t, Acc> grid;
  auto key = [voxel](const Vec3& p) {
    const int64_t x = int64_t(std::floor(p.x() / voxel)) + (1 << 20), y = int64_t(std::floor(p.y() / voxel)) + (1 << 20),
                  z = int64_t(std::floor(p.z() / voxel)) + (1 << 20);
    return (x << 42) | (y << 21) | z;
  };
  std::vector<int64_t> order;
  for (const PointCloud& v : views)
    for (const Vec3& p : v.points) {
      const int64_t k = key(p);
      Acc& a = grid[k];
      if (a.n == 0) order.push_back(k);
      a.sum += p;
      ++a.n;
    }
  PointCloud out;
  out.points.reserve(order.size());
  for (int64_t k : order) out.points.push_back(grid[k].sum / grid[k].n);
  return out;
}

BodyFrame register_body(const PointCloud& cloud, const std::string& position, double bed_z) {
  std::vector<Vec3> body;
  for (const Vec3& p : cloud.points)
    if (p.z() > bed_z + 0.015) body.push_back(p);
  if (body.size() < 200)
    fail("plan_trajectory: only " + std::to_string(body.size()) + " points above the bed in the fused cloud",
         "capture RGB-D views of the patient first (execute_robot to rgbd_overview with purpose rgbd_capture)");
  Eigen::Vector2d c = Eigen::Vector2d::Zero();
  for (const Vec3& p : body) c += p.head<2>();
  c /= double(body.size());
  Eigen::Matrix2d C = Eigen::Matrix2d::Zero();
  for (const Vec3& p : body) {
    const Eigen::Vector2d d = p.head<2>() - c;
    C += d * d.transpose();
  }
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es(C);
  Eigen::Vector2d u2 = es.eigenvectors().col(1);
  if (u2.x() < 0) u2 = -u2;  // the head lies toward +x of the bed
  const Vec3 u(u2.x(), u2.y(), 0), w(-u2.y(), u2.x(), 0);
  std::vector<double> ts, ls, zs;
  for (const Vec3& p : body) ts.push_back((p.head<2>() - c).dot(u2));
  const double t0 = percentile(ts, 0.001), t1 = percentile(ts, 0.999);
  for (size_t i = 0; i < body.size(); ++i) {
    if (ts[i] < t0 + 0.2 * (t1 - t0) || ts[i] > t1 - 0.2 * (t1 - t0)) continue;
    ls.push_back((body[i].head<2>() - c).dot(w.head<2>()));
    zs.push_back(body[i].z());
  }
  const double lmin = percentile(ls, 0.005), lmax = percentile(ls, 0.995), top = percentile(zs, 0.995);
  const double W = 0.5 * (lmax - lmin), H = 0.5 * (top - bed_z);
  BodyFrame f;
  f.position = position;
  f.length = t1 - t0;
  f.origin = Vec3(c.x(), c.y(), 0) + u * t0 + w * (0.5 * (lmin + lmax)) + Vec3(0, 0, bed_z + H);
  const Vec3 up(0, 0, 1);
  Vec3 bx, bz;
  const Vec3 by = u;
  if (position == "supine") bz = up, bx = by.cross(bz);
  else if (position == "prone") bz = -up, bx = by.cross(bz);
  else if (position == "left_lateral") bx = -up, bz = bx.cross(by);
  else if (position == "right_lateral") bx = up, bz = bx.cross(by);
  else fail("plan_trajectory: unknown patient position '" + position + "'");
  f.axes.col(0) = bx;
  f.axes.col(1) = by;
  f.axes.col(2) = bz;
  const bool lateral = position == "left_lateral" || position == "right_lateral";
  f.a = lateral ? H : W;
  f.b = lateral ? W : H;
  return f;
}

Vec3 pca_normal(const PointCloud& cloud, const BodyFrame& body, const Vec3& p, double radius) {
  Vec3 mean = Vec3::Zero();
  int n = 0;
  const double r2 = radius * radius;
  for (const Vec3& q : cloud.points)
    if ((q - p).squaredNorm() < r2) mean += q, ++n;
  if (n < 5) return body.radial(body.phi_of(p));
  mean /= n;
  Mat3 C = Mat3::Zero();
  for (const Vec3& q : cloud.points)
    if ((q - p).squaredNorm() < r2) C += (q - mean) * (q - mean).transpose();
  Eigen::SelfAdjointEigenSolver<Mat3> es(C);
  Vec3 nrm = es.eigenvectors().col(0);
  const Vec3 out = p - body.to_base(Vec3(0, body.to_body(p).y(), 0));
  if (nrm.dot(out) < 0) nrm = -nrm;
  return nrm.normalized();
}

std::optional<SurfaceHit> project_radial(const PointCloud& cloud, const BodyFrame& body, double y, double phi) {
  const Vec3 A = body.to_base(Vec3(0, y, 0)), d = body.radial(phi);
  double best = -1;
  Vec3 sum = Vec3::Zero();
  int n = 0;
  // Outermost points within 9 mm of the radial line; average those within 4 mm of the outermost.
  std::vector<std::pair<double, Vec3>> near;
  for (const Vec3& q : cloud.points) {
    const Vec3 v = q - A;
    const double s = v.dot(d);
    if (s <= 0) continue;
    if ((v - s * d).squaredNorm() > 0.009 * 0.009) continue;
    near.push_back({s, q});
    best = std::max(best, s);
  }
  if (best < 0) return std::nullopt;
  for (const auto& [s, q] : near)
    if (s > best - 0.004) sum += s * d, ++n;
  SurfaceHit h;
  h.point = A + sum / n;
  h.normal = pca_normal(cloud, body, h.point);
  return h;
}

Pose probe_pose(const BodyFrame& body, const Vec3& point, const Vec3& normal, const std::string& orientation,
                const Vec3& travel) {
  const Vec3 z = -normal;
  Vec3 lon = body.axes.col(1) - z * z.dot(body.axes.col(1));
  lon.normalize();
  Vec3 tr = z.cross(lon).normalized();
  if (tr.dot(body.axes.col(0) + 0.3 * body.axes.col(2)) < 0) tr = -tr;
  Vec3 x;
  if (orientation == "longitudinal") x = lon;
  else if (orientation == "transverse") x = tr;
  else {
    // Oblique: 45° between longitudinal and transverse, turned toward the direction of travel when the path
    // has a transverse component; a purely craniocaudal path uses lon + tr.
    const double ct = travel.dot(tr), cl = travel.dot(lon);
    const double sgn = std::abs(ct) > 0.2 && ct * cl < 0 ? -1.0 : 1.0;
    x = (lon + sgn * tr).normalized();
  }
  Pose p;
  p.p = point;
  p.R.col(0) = x;
  p.R.col(2) = z;
  p.R.col(1) = z.cross(x);
  return p;
}

Plan project_nodes(const PointCloud& cloud, const BodyFrame& body, const std::vector<PathNode>& nodes,
                   const std::string& orientation) {
  Plan plan;
  plan.nodes = nodes;
  std::vector<std::optional<SurfaceHit>> raw;
  for (const PathNode& n : nodes) raw.push_back(project_radial(cloud, body, n.y, n.phi));
  // Holes in the cloud: interpolate between the nearest projected nodes; drop unseen ends.
  std::vector<SurfaceHit> hits;
  plan.nodes.clear();
  int prev = -1;
  for (int i = 0; i < int(raw.size()); ++i) {
    if (!raw[i]) continue;
    if (prev >= 0)
      for (int j = prev + 1; j < i; ++j) {
        const double t = double(j - prev) / (i - prev);
        SurfaceHit h;
        h.point = (1 - t) * raw[prev]->point + t * raw[i]->point;
        h.normal = ((1 - t) * raw[prev]->normal + t * raw[i]->normal).normalized();
        hits.push_back(h);
        plan.nodes.push_back(nodes[j]);
      }
    hits.push_back(*raw[i]);
    plan.nodes.push_back(nodes[i]);
    prev = i;
  }
  if (hits.size() < 2) {
    plan.message = "the body surface along the path was not seen by the camera";
    return plan;
  }
  // Keep consecutive waypoints within 10 mm (the projection can step outward where the cloud has a ridge, and
  // the safety supervisor refuses steps over 12 mm): insert interpolated nodes and surface points.
  {
    std::vector<SurfaceHit> dense;
    std::vector<PathNode> dense_nodes;
    for (size_t i = 0; i < hits.size(); ++i) {
      if (i > 0) {
        const double d = (hits[i].point - hits[i - 1].point).norm();
        const int extra = int(std::ceil(d / 0.010)) - 1;
        for (int k = 1; k <= extra; ++k) {
          const double t = double(k) / (extra + 1);
          SurfaceHit h;
          h.point = (1 - t) * hits[i - 1].point + t * hits[i].point;
          h.normal = ((1 - t) * hits[i - 1].normal + t * hits[i].normal).normalized();
          dense.push_back(h);
          dense_nodes.push_back({(1 - t) * plan.nodes[i - 1].y + t * plan.nodes[i].y,
                                 plan.nodes[i - 1].phi + t * wrap(plan.nodes[i].phi - plan.nodes[i - 1].phi)});
        }
      }
      dense.push_back(hits[i]);
      dense_nodes.push_back(plan.nodes[i]);
    }
    hits = std::move(dense);
    plan.nodes = std::move(dense_nodes);
  }
  for (size_t i = 0; i < hits.size(); ++i) {
    // One travel direction for the whole path, so an oblique plane keeps its sense from waypoint to waypoint.
    const Vec3 travel = (hits.back().point - hits.front().point).normalized();
    Waypoint w;
    w.surface_point = hits[i].point;
    w.normal = hits[i].normal;
    w.pose = probe_pose(body, hits[i].point, hits[i].normal, orientation, travel);
    plan.trajectory.waypoints.push_back(w);
  }
  plan.ok = !hits.empty();
  return plan;
}

namespace {
// Organ-specific offsets from the landmark line (as RUSSAgent's planner applies per organ): lateral mm
// toward the patient's left (+) / right (-) for organs that lie beside a midline landmark path.
double organ_lateral_offset_mm(const std::string& organ) {
  if (organ == "ivc") return -26;  // the beams converge toward the body axis: aim wide of the 2.2 cm offset
  if (organ == "aorta") return 10;
  // The splenorenal recess lies at the upper pole of the left kidney, behind the midaxillary line.
  if (organ == "splenorenal_recess") return -14;
  return 0;
}
}  // namespace

Plan plan_path(const PointCloud& cloud, const BodyFrame& body, const Atlas& atlas, const PlanRequest& req, double spacing) {
  Plan plan;
  std::vector<double> aim;  // per landmark: the original angle when it had to be moved, else NaN
  auto locate = [&](const std::string& code, PathNode& node) -> bool {
    auto it = atlas.landmarks.find(code);
    if (it == atlas.landmarks.end()) {
      plan.message = "the atlas has no landmark '" + code + "'";
      return false;
    }
    node.y = it->second.first * body.length;
    node.phi = it->second.second;
    // Step toward the upward-facing side until the surface there was seen and faces sideways or up.
    const double up_phi = body.phi_of(body.to_base(Vec3(0, node.y, 0)) + Vec3(0, 0, 1));
    const double dir = wrap(up_phi - node.phi) >= 0 ? 1.0 : -1.0;
    for (int step = 0; step <= 36; ++step) {
      const double phi = node.phi + dir * step * (kPi / 36);
      auto h = project_radial(cloud, body, node.y, phi);
      if (h && h->normal.z() > -0.05) {
        if (step > 0)
          plan.notes.push_back(code + " lies against the bed; using the nearest reachable point " +
                               std::to_string(int(std::round(step * 5.0))) + " degrees around the body, probe angled toward it");
        aim.push_back(step > 0 ? node.phi : std::nan(""));
        node.phi = phi;
        return true;
      }
    }
    plan.message = "landmark " + code + " is not reachable in the captured views";
    return false;
  };
  PathNode s, e;
  if (!locate(req.start, s) || !locate(req.end, e)) return plan;
  // Organ-specific lateral offset, converted to an angle on the cross-section.
  double off = organ_lateral_offset_mm(req.organ) * 1e-3;
  if (off != 0) {
    // Where the offset would put an end on skin the camera did not see (against the bed), use less of it.
    auto seen = [&](const PathNode& n) {
      const auto h = project_radial(cloud, body, n.y, n.phi);
      return h && h->normal.z() > -0.05;
    };
    auto shifted = [&](PathNode n, double o) {
      const double rho = std::hypot(body.a * std::sin(n.phi), body.b * std::cos(n.phi));
      // d(phi) for a lateral displacement on the anterior/posterior surface: x = a sin(phi).
      n.phi += std::abs(std::cos(n.phi)) > 0.3 ? o / (body.a * std::cos(n.phi)) : o / rho;
      return n;
    };
    while (std::abs(off) > 1e-3 && !(seen(shifted(s, off)) && seen(shifted(e, off)))) off *= 0.5;
    if (std::abs(off) <= 1e-3) off = 0;
    s = shifted(s, off), e = shifted(e, off);
    plan.notes.push_back("path offset " + std::to_string(int(std::abs(off) * 1e3)) + " mm to the patient's " +
                         (off < 0 ? "right" : "left") + " of the landmark line for the " + req.organ);
  }
  // Path in (y, phi); phi interpolated the short way round.
  const double dphi = wrap(e.phi - s.phi);
  const double rho = 0.5 * (body.a + body.b);
  const double len = std::hypot(e.y - s.y, dphi * rho);
  const int n = std::max(2, int(std::ceil(len / spacing)) + 1);
  std::vector<PathNode> nodes;
  for (int i = 0; i < n; ++i) {
    const double t = double(i) / (n - 1);
    nodes.push_back({s.y + t * (e.y - s.y), s.phi + t * dphi});
  }
  Plan p = project_nodes(cloud, body, nodes, req.orientation);
  // A landmark that had to be moved: angle the probe 18° back toward where it lies (the first such end).
  for (int end = 0; end < 2; ++end)
    if (!std::isnan(aim[end])) {
      p.aim.landmark_phi = aim[end];
      p.aim.used_phi = (end == 0 ? s : e).phi;
      break;
    }
  if (p.ok) aim_probe(p, body, p.aim);
  p.notes = plan.notes;
  return p;
}

void aim_probe(Plan& p, const BodyFrame& body, const ProbeAim& aim) {
  if (!aim.active()) return;
  const double orig = aim.landmark_phi, used = aim.used_phi;
  for (Waypoint& w : p.trajectory.waypoints) {
    const Vec3 toward = body.to_base(Vec3(body.a * std::sin(orig), body.to_body(w.surface_point).y(), -body.b * std::cos(orig))) -
                        body.to_base(Vec3(body.a * std::sin(used), body.to_body(w.surface_point).y(), -body.b * std::cos(used)));
    Vec3 t = toward - w.normal * w.normal.dot(toward);
    if (t.norm() < 1e-6) continue;
    t.normalize();
    const double tau = 18.0 * kPi / 180;
    const Vec3 z = (-w.normal * std::cos(tau) + t * std::sin(tau)).normalized();
    Vec3 x = w.pose.R.col(0) - z * z.dot(w.pose.R.col(0));
    x.normalize();
    w.pose.R.col(0) = x;
    w.pose.R.col(2) = z;
    w.pose.R.col(1) = z.cross(x);
  }
  p.aim = aim;
}

}  // namespace russ::rt
