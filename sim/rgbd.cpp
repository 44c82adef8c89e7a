// Ray-cast depth camera over the torso (elliptic cylinder) and the bed plane (see rgbd.h).
#include "sim/rgbd.h"

#include <cmath>

#include "sim/random.h"

namespace russ::sim {

DepthImage capture_depth(const World& world, const Rigid& cam, const CameraSpec& spec, uint64_t noise_seed) {
  DepthImage img;
  img.spec = spec;
  img.depth.assign(size_t(spec.width) * spec.height, 0.f);
  const Rigid body = world.body_pose();
  const Rigid inv = body.inverse();
  const Torso& torso = world.patient().torso();
  const double fx = 0.5 * spec.width / std::tan(0.5 * spec.hfov_rad), fy = 0.5 * spec.height / std::tan(0.5 * spec.vfov_rad);
  Rng rng(noise_seed);
  for (int v = 0; v < spec.height; ++v)
    for (int u = 0; u < spec.width; ++u) {
      Vec3 dc((u + 0.5 - 0.5 * spec.width) / fx, (v + 0.5 - 0.5 * spec.height) / fy, 1.0);
      const Vec3 dw = cam.rotate(dc.normalized());
      const Vec3 ow = cam.t;
      double best = 1e9;
      // Torso.
      const Vec3 ob = inv.apply(ow), db = inv.rotate(dw);
      double t0, t1;
      if (torso.intersect(ob, db, t0, t1) && t0 > 0) {
        const double y = ob.y() + t0 * db.y();
        if (y >= torso.y0 && y <= torso.y1) best = t0;
      }
      // Bed top (z = 0, 0.8 m wide, 2 m long, centred on the origin).
      if (dw.z() < -1e-6) {
        const double t = -ow.z() / dw.z();
        const Vec3 p = ow + t * dw;
        if (t > 0 && t < best && std::abs(p.x()) < 1.0 && std::abs(p.y()) < 0.4) best = t;
      }
      if (best > 1e8) continue;
      const double z = best * dc.normalized().z();
      if (z < spec.min_range_m || z > spec.max_range_m) continue;
      if (rng.bernoulli(spec.dropout)) continue;
      const double zn = z + rng.normal(0, spec.noise_m * z * z);
      img.depth[size_t(v) * spec.width + u] = float(zn);
      img.points.push_back(dc * zn);  // dc has z = 1, so dc·z is the point at depth z
    }
  return img;
}

}  // namespace russ::sim
