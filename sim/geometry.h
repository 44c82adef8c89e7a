// Geometry of the virtual patient: rigid poses, analytic ellipsoids with ray-interval queries, and the
// elliptic-cylinder torso. Everything is in metres. Deliberately no meshes: every shape is analytic so a
// scanline costs a handful of quadratic solves.
#pragma once

#include <Eigen/Dense>

namespace russ::sim {

using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;

// x_world = R * x_local + t
struct Rigid {
  Mat3 R = Mat3::Identity();
  Vec3 t = Vec3::Zero();
  Vec3 apply(const Vec3& p) const { return R * p + t; }
  Vec3 rotate(const Vec3& v) const { return R * v; }
  Rigid inverse() const { return {R.transpose(), -(R.transpose() * t)}; }
  Rigid operator*(const Rigid& o) const { return {R * o.R, R * o.t + t}; }
};

// Rotation of `angle` radians about unit axis `axis`.
Mat3 axis_angle(const Vec3& axis, double angle);

// Oriented ellipsoid: points p with |S^-1 A^T (p - c)| <= 1 (A: columns are the local axes).
struct Ellipsoid {
  Vec3 center = Vec3::Zero();
  Mat3 axes = Mat3::Identity();  // orthonormal columns
  Vec3 radii = Vec3::Ones();
  double bound = 1.0;            // bounding-sphere radius (max of radii)

  static Ellipsoid make(const Vec3& center, const Vec3& radii, const Mat3& axes = Mat3::Identity());
  // Ellipsoid elongated along the segment a→b with the given cross radius (a capsule-like tube piece).
  static Ellipsoid segment(const Vec3& a, const Vec3& b, double radius, double radius2 = -1);
  bool contains(const Vec3& p) const;
  // Interval [t0, t1] of o + t d (d unit) inside the ellipsoid; false if the ray misses.
  bool intersect(const Vec3& o, const Vec3& d, double& t0, double& t1) const;
};

// Torso cross-section: ellipse (x/a)^2 + (z/b)^2 = 1 in body coordinates, y in [y0, y1].
struct Torso {
  double a = 0.16, b = 0.11, y0 = -0.06, y1 = 0.60;
  // Ray entry/exit parameters against the infinite elliptic cylinder; false if it misses.
  bool intersect(const Vec3& o, const Vec3& d, double& t0, double& t1) const;
  // Normalised radius (1 on the skin) and approximate depth below the skin along the radial line.
  double radius_norm(const Vec3& p) const;
  double depth_below_skin(const Vec3& p) const;
  // Point on the skin at craniocaudal level y and angle phi (0 = posterior midline, pi/2 = patient's left,
  // pi = anterior midline, -pi/2 = patient's right), and its outward normal.
  Vec3 surface(double y, double phi) const;
  Vec3 normal(double y, double phi) const;
  bool inside(const Vec3& p) const { return p.y() >= y0 && p.y() <= y1 && radius_norm(p) <= 1.0; }
};

}  // namespace russ::sim
