// Ray–shape intersections for the analytic patient (ellipsoids, elliptic-cylinder torso).
#include "sim/geometry.h"

#include <algorithm>
#include <cmath>

namespace russ::sim {

Mat3 axis_angle(const Vec3& axis, double angle) { return Eigen::AngleAxisd(angle, axis.normalized()).toRotationMatrix(); }

Ellipsoid Ellipsoid::make(const Vec3& center, const Vec3& radii, const Mat3& axes) {
  Ellipsoid e;
  e.center = center;
  e.radii = radii;
  e.axes = axes;
  e.bound = radii.maxCoeff();
  return e;
}

Ellipsoid Ellipsoid::segment(const Vec3& a, const Vec3& b, double radius, double radius2) {
  if (radius2 <= 0) radius2 = radius;
  Vec3 d = b - a;
  const double len = d.norm();
  Vec3 z = len > 1e-9 ? Vec3(d / len) : Vec3::UnitY();
  Vec3 helper = std::abs(z.x()) < 0.9 ? Vec3::UnitX() : Vec3::UnitZ();
  Vec3 x = helper.cross(z).normalized();
  Vec3 y = z.cross(x);
  Mat3 A;
  A.col(0) = x;
  A.col(1) = y;
  A.col(2) = z;
  // Half-length padded by the radius so consecutive segments overlap into a smooth tube.
  return make(0.5 * (a + b), Vec3(radius, radius2, 0.5 * len + radius), A);
}

bool Ellipsoid::contains(const Vec3& p) const {
  Vec3 q = axes.transpose() * (p - center);
  return (q.array() / radii.array()).matrix().squaredNorm() <= 1.0;
}

bool Ellipsoid::intersect(const Vec3& o, const Vec3& d, double& t0, double& t1) const {
  const Vec3 oc = o - center;
  // Bounding-sphere rejection first: most shapes miss most rays.
  const double b_s = oc.dot(d);
  const double c_s = oc.squaredNorm() - bound * bound;
  if (c_s > 0 && b_s > 0) return false;
  if (b_s * b_s - c_s < 0) return false;
  Vec3 ol = (axes.transpose() * oc).cwiseQuotient(radii);
  Vec3 dl = (axes.transpose() * d).cwiseQuotient(radii);
  const double A = dl.squaredNorm(), B = ol.dot(dl), C = ol.squaredNorm() - 1.0;
  const double disc = B * B - A * C;
  if (disc <= 0) return false;
  const double s = std::sqrt(disc);
  t0 = (-B - s) / A;
  t1 = (-B + s) / A;
  return t1 > 0;
}

bool Torso::intersect(const Vec3& o, const Vec3& d, double& t0, double& t1) const {
  const double ox = o.x() / a, oz = o.z() / b, dx = d.x() / a, dz = d.z() / b;
  const double A = dx * dx + dz * dz, B = ox * dx + oz * dz, C = ox * ox + oz * oz - 1.0;
  if (A < 1e-15) {
    if (C > 0) return false;
    t0 = -1e9;
    t1 = 1e9;
    return true;
  }
  const double disc = B * B - A * C;
  if (disc <= 0) return false;
  const double s = std::sqrt(disc);
  t0 = (-B - s) / A;
  t1 = (-B + s) / A;
  return true;
}

double Torso::radius_norm(const Vec3& p) const {
  const double x = p.x() / a, z = p.z() / b;
  return std::sqrt(x * x + z * z);
}

double Torso::depth_below_skin(const Vec3& p) const {
  const double r = radius_norm(p);
  const double rho = std::hypot(p.x(), p.z());
  if (r < 1e-9) return std::min(a, b);
  return (1.0 - r) * rho / r;  // along the radial line: surface at rho / r
}

Vec3 Torso::surface(double y, double phi) const { return Vec3(a * std::sin(phi), y, -b * std::cos(phi)); }

Vec3 Torso::normal(double y, double phi) const {
  Vec3 n(std::sin(phi) / a, 0.0, -std::cos(phi) / b);
  return n.normalized();
}

}  // namespace russ::sim
