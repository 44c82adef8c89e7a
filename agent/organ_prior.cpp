// Population-atlas organ prior (see organ_prior.h).
#include "agent/organ_prior.h"

#include <algorithm>
#include <cmath>
#include <vector>

namespace russ::rt {

namespace {

// Craniocaudal organ shifts (m, per unit respiratory gain; caudal positive) to consider for a breathing state:
// a held deep breath, or any phase of quiet breathing.
std::vector<double> resp_shifts(const AtlasPatient& ap, BreathState b) {
  if (b == BreathState::Held) return {ap.resp_deep_m};
  std::vector<double> v = {0.0, 0.5 * ap.resp_free_m, ap.resp_free_m};
  if (b == BreathState::Mixed) v.push_back(ap.resp_deep_m);
  return v;
}

// Distance from q to the ellipsoid (0 inside): the radial scaling of the centre–point segment, exact for spheres.
double ellipsoid_distance(const AtlasShape& s, const Vec3& q) {
  const Vec3 d = q - s.center;
  const Vec3 u = (s.axes.transpose() * d).cwiseQuotient(s.radii);
  const double r = u.norm();
  return r <= 1.0 ? 0.0 : d.norm() * (1.0 - 1.0 / r);
}

// A registered-body point in atlas patient ap's body coordinates.
Vec3 to_atlas(const BodyFrame& body, const AtlasPatient& ap, const Vec3& p) {
  const Vec3 q = body.to_body(p);
  return Vec3(q.x() / body.a * ap.a, q.y() / body.length * ap.length, q.z() / body.b * ap.b);
}

}  // namespace

std::string atlas_organ_key(const Atlas& atlas, const std::string& organ, const std::string& side) {
  if (!atlas.patients.empty() && !side.empty() && atlas.patients.front().organs.count(organ + "_" + side))
    return organ + "_" + side;
  if (!atlas.patients.empty() && atlas.patients.front().organs.count(organ + "_right") && !atlas.patients.front().organs.count(organ))
    return organ + "_right";  // sided organ asked without a side: the catalog's default side
  return organ;
}

std::optional<double> atlas_organ_distance(const Atlas& atlas, const BodyFrame& body, const std::string& key,
                                           const Vec3& p, BreathState breath) {
  std::vector<double> d;
  for (const AtlasPatient& ap : atlas.patients) {
    auto it = ap.organs.find(key);
    if (it == ap.organs.end() || it->second.empty()) continue;
    const Vec3 q = to_atlas(body, ap, p);
    double best = 1e9;
    for (double shift : resp_shifts(ap, breath))
      for (const AtlasShape& s : it->second) best = std::min(best, ellipsoid_distance(s, q + Vec3(0, s.resp_gain * shift, 0)));
    d.push_back(best);
  }
  if (d.empty()) return std::nullopt;
  std::nth_element(d.begin(), d.begin() + d.size() / 2, d.end());
  return d[d.size() / 2];
}

std::optional<Vec3> atlas_organ_position(const Atlas& atlas, const BodyFrame& body, const std::string& key,
                                         BreathState breath) {
  Vec3 sum = Vec3::Zero();
  int n = 0;
  for (const AtlasPatient& ap : atlas.patients) {
    auto it = ap.organs.find(key);
    if (it == ap.organs.end() || it->second.empty()) continue;
    Vec3 c = Vec3::Zero();
    double w = 0, gain = 0;
    for (const AtlasShape& s : it->second) {
      const double v = s.radii.prod();
      c += v * s.center, gain += v * s.resp_gain, w += v;
    }
    c /= w, gain /= w;
    // Expected diaphragm shift: deep inspiration when held, mid-cycle when breathing freely, between the two
    // when the hold ended during the sweep.
    const double shift = breath == BreathState::Held  ? ap.resp_deep_m
                         : breath == BreathState::Free ? 0.5 * ap.resp_free_m
                                                       : 0.5 * (ap.resp_deep_m + 0.5 * ap.resp_free_m);
    c.y() -= gain * shift;
    // Back into the registered body through the normalised coordinates.
    sum += body.to_base(Vec3(c.x() / ap.a * body.a, c.y() / ap.length * body.length, c.z() / ap.b * body.b));
    ++n;
  }
  if (n == 0) return std::nullopt;
  return sum / n;
}

}  // namespace russ::rt
