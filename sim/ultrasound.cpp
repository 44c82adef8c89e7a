// Scanline ray-casting B-mode simulator (see ultrasound.h for the model and its sources).
#include "sim/ultrasound.h"

#include <algorithm>
#include <array>
#include <cmath>

#include "sim/random.h"

namespace russ::sim {

namespace {

struct Interval {
  double t0, t1;
  int priority;
  int shape;
};

// Per-tissue constants derived from the table once.
struct TissueLut {
  std::array<double, int(Tissue::Count)> z, att_per_sample, echo, het;
  double spacing_m = 0;
};
TissueLut make_lut(const ProbeSpec& spec) {
  TissueLut L;
  L.spacing_m = spec.depth_m / spec.samples;
  const double dx_cm = L.spacing_m * 100.0;
  for (int i = 0; i < int(Tissue::Count); ++i) {
    const TissueProps& p = tissue_props(Tissue(i));
    L.z[i] = p.impedance_mrayl;
    L.att_per_sample[i] = std::pow(10.0, -2.0 * p.atten_db_cm_mhz * spec.freq_mhz * dx_cm / 10.0);
    L.echo[i] = p.echo_db <= -99 ? 0.0 : std::pow(10.0, p.echo_db / 10.0);
    L.het[i] = p.heterogeneity_db;
  }
  return L;
}

// Value noise in [-1, 1] on a 6 mm lattice, trilinear.
double texture(const Vec3& p, uint64_t seed) {
  const double s = 1.0 / 0.006;
  const double x = p.x() * s, y = p.y() * s, z = p.z() * s;
  const int64_t ix = int64_t(std::floor(x)), iy = int64_t(std::floor(y)), iz = int64_t(std::floor(z));
  const double fx = x - ix, fy = y - iy, fz = z - iz;
  double v = 0;
  for (int c = 0; c < 8; ++c) {
    const int dx = c & 1, dy = (c >> 1) & 1, dz = (c >> 2) & 1;
    const double w = (dx ? fx : 1 - fx) * (dy ? fy : 1 - fy) * (dz ? fz : 1 - fz);
    v += w * (2.0 * hash_unit(hash3(ix + dx, iy + dy, iz + dz, seed)) - 1.0);
  }
  return v;
}

constexpr double kSpecularGain = 4.0;
constexpr double kLn10 = 2.302585092994045684;
constexpr double kNoiseFloor = 3e-6;  // ≈ -55 dB electronic noise

}  // namespace

Vec3 SimFrame::sample_position(int line, int sample) const {
  const double th = spec.line_angle(line);
  const Vec3 x = probe_pose.R.col(0), z = probe_pose.R.col(2);
  const Vec3 c = probe_pose.t - spec.radius_m * z;
  const Vec3 d = std::sin(th) * x + std::cos(th) * z;
  return c + d * (spec.radius_m + spec.sample_depth(sample));
}

SimFrame render_frame(const World& world, const Rigid& probe_pose, double force_n, const ProbeSpec& spec) {
  static thread_local TissueLut lut;
  static thread_local ProbeSpec lut_spec{};
  static thread_local bool lut_ready = false;
  if (!lut_ready || lut_spec.samples != spec.samples || lut_spec.depth_m != spec.depth_m ||
      lut_spec.freq_mhz != spec.freq_mhz) {
    lut = make_lut(spec);
    lut_spec = spec;
    lut_ready = true;
  }
  const Patient& P = world.patient();
  const PatientTraits& tr = P.traits();
  const Torso& torso = P.torso();
  const int N = spec.lines, S = spec.samples;
  const double dr = lut.spacing_m;

  SimFrame f;
  f.spec = spec;
  f.bmode.assign(size_t(N) * S, 0.f);
  f.tissue.assign(size_t(N) * S, 0);
  f.organ.assign(size_t(N) * S, 0);
  f.transmit.assign(size_t(N) * S, 0.f);
  f.line_contact.assign(N, 0);
  f.probe_pose = probe_pose;
  f.time_s = world.time();
  f.force_n = force_n;

  // Everything in body coordinates; respiration shifts each shape caudally by gain × shift.
  const Rigid body = world.body_pose();
  const Rigid inv = body.inverse();
  const double shift = world.resp_shift(world.time());
  const bool arms = world.arms_up();
  const auto& shapes = P.shapes();
  std::vector<Vec3> offsets(shapes.size());
  for (size_t i = 0; i < shapes.size(); ++i)
    offsets[i] = Vec3(0, -shapes[i].resp_gain * shift + (arms ? shapes[i].spread : 0.0), 0);

  const double indent_m = std::max(0.0, force_n) / tr.stiffness_n_per_mm * 1e-3;
  const Vec3 px = inv.rotate(probe_pose.R.col(0)), pz = inv.rotate(probe_pose.R.col(2));
  const Vec3 apex = inv.apply(probe_pose.t) + pz * indent_m;
  const Vec3 centre = apex - spec.radius_m * pz;
  const uint64_t speckle_seed = P.seed() * 7919 + 17, texture_seed = P.seed() * 104729 + 3;

  // Scratch buffers reused across frames of a thread (a fresh 128 KiB allocation per frame costs page faults).
  static thread_local std::vector<float> inten, tmp;
  static thread_local std::vector<Interval> hits;
  static thread_local std::vector<uint8_t> lab_t, lab_o;
  static thread_local std::vector<int> near_plane;
  inten.assign(size_t(N) * S, 0.f);
  tmp.resize(inten.size());
  lab_t.resize(S), lab_o.resize(S);
  // Every scanline lies in the image plane (through `centre`, spanned by px and pz): a shape whose bounding
  // sphere misses that plane misses every line of the frame.
  const Vec3 plane_n = px.cross(pz).normalized();
  near_plane.clear();
  for (size_t si = 0; si < shapes.size(); ++si)
    if (std::abs(plane_n.dot(shapes[si].e.center + offsets[si] - centre)) <= shapes[si].e.bound * (1 + 1e-9) + 1e-9)
      near_plane.push_back(int(si));
  // Fully developed speckle: exponentially distributed intensity, drawn through a 4096-entry quantile table.
  static const std::vector<double> exp_lut = [] {
    std::vector<double> v(4096);
    for (int i = 0; i < 4096; ++i) v[i] = -std::log((i + 0.5) / 4096.0);
    return v;
  }();
  std::vector<double> tgc(S);
  for (int k = 0; k < S; ++k) tgc[k] = std::pow(10.0, spec.tgc_db_per_cm * spec.sample_depth(k) * 100.0 / 10.0);

  for (int i = 0; i < N; ++i) {
    const double th = spec.line_angle(i);
    const Vec3 d = std::sin(th) * px + std::cos(th) * pz;
    const Vec3 e = centre + spec.radius_m * d;  // element position
    float* out = &inten[size_t(i) * S];
    double t_in, t_out;
    const bool hit_body = torso.intersect(e, d, t_in, t_out) && t_out > 0;
    // Gap between the element and the skin along its ray; negative when pressed in.
    const double gap_mm = hit_body ? t_in * 1e3 : 1e9;
    const bool contact = hit_body && gap_mm <= tr.conformity_mm;
    if (!contact) {
      // Lens/air ring-down: a few bright bands decaying over the first centimetre, then noise.
      for (int k = 0; k < S; ++k) {
        const double depth_mm = spec.sample_depth(k) * 1e3;
        const double band = (std::fmod(depth_mm, 2.2) < 0.9) ? 1.0 : 0.25;
        const double ring = 0.6 * band * std::exp(-depth_mm / 1.5);
        const double n = hash_unit(hash3(i, k, int64_t(world.time() * 1000), speckle_seed));
        out[k] = float(ring + kNoiseFloor * -std::log(n));
      }
      continue;
    }
    f.line_contact[i] = 1;
    const Vec3 o = e + d * t_in;  // tissue conforms to the face: the first sample is the skin
    // Organ intervals along the ray.
    hits.clear();
    const double tmax = spec.depth_m;
    for (const int sj : near_plane) {
      const size_t si = size_t(sj);
      double a0, a1;
      if (shapes[si].e.intersect(o - offsets[si], d, a0, a1) && a1 > 0 && a0 < tmax)
        hits.push_back({a0, a1, shapes[si].priority, int(si)});
    }
    std::sort(hits.begin(), hits.end(), [](const Interval& a, const Interval& b) { return a.priority < b.priority; });
    // Layers (skin, fat, muscle, viscera) by depth below the skin, outside the torso is air.
    const double fat = tr.fat_m;
    for (int k = 0; k < S; ++k) {
      const Vec3 p = o + d * spec.sample_depth(k);
      Tissue t;
      // Torso::inside and Torso::depth_below_skin inlined (one normalised radius per sample); the muscle
      // thickness (0.009–0.029 m) is only needed between the fat and 2.9 cm below it.
      const double xn = p.x() / torso.a, zn = p.z() / torso.b, r = std::sqrt(xn * xn + zn * zn);
      if (!(p.y() >= torso.y0 && p.y() <= torso.y1 && r <= 1.0)) t = Tissue::Outside;
      else {
        const double dep = r < 1e-9 ? std::min(torso.a, torso.b) : (1.0 - r) * std::sqrt(p.x() * p.x() + p.z() * p.z()) / r;
        if (dep < 0.0018) t = Tissue::Skin;
        else if (dep < fat) t = Tissue::Fat;
        else if (dep >= fat + 0.029) t = Tissue::Viscera;
        else {
          const double muscle = 0.009 + 0.02 * std::pow(std::max(0.0, -p.z() / torso.b), 3);
          t = dep < fat + muscle ? Tissue::Muscle : Tissue::Viscera;
        }
      }
      lab_t[k] = uint8_t(t);
      lab_o[k] = uint8_t(t == Tissue::Muscle ? Organ::Muscle : Organ::None);
    }
    for (const Interval& h : hits) {
      const int k0 = std::max(0, int(std::ceil(h.t0 / dr - 0.5))), k1 = std::min(S - 1, int(std::floor(h.t1 / dr - 0.5)));
      const Shape& sh = shapes[h.shape];
      for (int k = k0; k <= k1; ++k) {
        if (lab_t[k] == uint8_t(Tissue::Outside) || lab_t[k] == uint8_t(Tissue::Skin)) continue;
        lab_t[k] = uint8_t(sh.tissue);
        lab_o[k] = uint8_t(sh.organ);
      }
    }
    // Acoustics along the line.
    double I = 1.0;  // two-way transmitted intensity
    uint8_t prev = uint8_t(Tissue::Skin);
    int reverb_at = -1;
    double reverb_amp = 0, tex_gain = 1.0;
    for (int k = 0; k < S; ++k) {
      const uint8_t t = lab_t[k];
      double spec_echo = 0;
      if (t != prev) {
        const double z1 = lut.z[prev], z2 = lut.z[t];
        const double R = ((z2 - z1) / (z2 + z1)) * ((z2 - z1) / (z2 + z1));
        spec_echo = R * I * kSpecularGain;
        if (R > 0.9 && reverb_at < 0) reverb_at = k, reverb_amp = spec_echo;
        I *= (1.0 - R) * (1.0 - R);
        prev = t;
      }
      I *= lut.att_per_sample[t];
      double v = spec_echo;
      if (lut.echo[t] > 0 && I > 1e-12) {
        const Vec3 q = o + d * spec.sample_depth(k);  // body coordinates: speckle is fixed to the tissue
        const uint64_t hsh = hash3(int64_t(std::floor(q.x() * 2000)), int64_t(std::floor(q.y() * 2000)),
                                   int64_t(std::floor(q.z() * 2500)), speckle_seed + t);
        // Low-frequency texture, refreshed every 4th sample (its lattice is 6 mm, a sample 0.6 mm).
        if (lut.het[t] > 0 && (k & 3) == 0) tex_gain = std::exp(kLn10 / 10.0 * lut.het[t] * texture(q, texture_seed + t));
        v += lut.echo[t] * exp_lut[hsh >> 52] * (lut.het[t] > 0 ? tex_gain : 1.0) * I;
      }
      if (reverb_at > 0 && k > reverb_at && k % reverb_at == 0) v += reverb_amp * std::pow(0.2, double(k / reverb_at));
      const size_t idx = f.index(i, k);
      out[k] = float(v * tgc[k] + kNoiseFloor * hash_unit(hash3(i, k, 7, speckle_seed)));
      f.tissue[idx] = t;
      f.organ[idx] = lab_o[k];
      f.transmit[idx] = float(I * tgc[k]);
    }
  }
  // PSF: separable [1 2 1]/4 axially and laterally on the pre-scan grid, then log compression.
  for (int i = 0; i < N; ++i)
    for (int k = 0; k < S; ++k) {
      const float a = inten[size_t(i) * S + std::max(0, k - 1)], b = inten[size_t(i) * S + k],
                  c = inten[size_t(i) * S + std::min(S - 1, k + 1)];
      tmp[size_t(i) * S + k] = 0.25f * a + 0.5f * b + 0.25f * c;
    }
  const float dr_db = float(spec.dynamic_range_db);
  for (int i = 0; i < N; ++i)
    for (int k = 0; k < S; ++k) {
      const float a = tmp[size_t(std::max(0, i - 1)) * S + k], b = tmp[size_t(i) * S + k],
                  c = tmp[size_t(std::min(N - 1, i + 1)) * S + k];
      const float v = 0.25f * a + 0.5f * b + 0.25f * c;
      const float db = 10.f * std::log10(v + 1e-12f);
      f.bmode[size_t(i) * S + k] = std::clamp((db + dr_db) / dr_db, 0.f, 1.f);
    }
  return f;
}

OrganSection organ_section(const SimFrame& f, Organ o) {
  OrganSection s;
  const ProbeSpec& sp = f.spec;
  const double dtheta = sp.fov_rad / (sp.lines - 1), dr_mm = sp.depth_m / sp.samples * 1e3;
  double wsum = 0, lat = 0, dep = 0;
  for (int i = 0; i < sp.lines; ++i) {
    const double th = sp.line_angle(i);
    for (int k = 0; k < sp.samples; ++k) {
      if (f.organ[f.index(i, k)] != uint8_t(o)) continue;
      const double r_mm = (sp.radius_m + sp.sample_depth(k)) * 1e3;
      const double area = r_mm * dtheta * dr_mm;
      s.area_mm2 += area;
      const bool seen = f.line_contact[i] && f.transmit[f.index(i, k)] > 1e-3f;
      if (seen) {
        s.visible_mm2 += area;
        lat += area * r_mm * std::sin(th);
        dep += area * r_mm * std::cos(th);
        wsum += area;
      }
    }
  }
  if (wsum > 0) {
    s.lateral_mm = lat / wsum;
    s.depth_mm = dep / wsum - sp.radius_m * 1e3;
  }
  return s;
}

}  // namespace russ::sim
