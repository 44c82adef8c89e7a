// Ultrasound — a convex abdominal probe (128 scanlines, 70° fan, 16 cm, 3.5 MHz) ray-cast through the
// patient's tissue labels: interface reflection R = ((Z2-Z1)/(Z2+Z1))², two-way attenuation in dB/(cm·MHz),
// spatially fixed speckle (so a re-scan of the same tissue looks the same), low-frequency texture, PSF blur,
// TGC and log compression; bone and gas shadow because they reflect and attenuate; a scanline whose element
// is not coupled to the skin (tilt, too little force) shows only ring-down. Formulas and numbers:
// shared/research/us_sim_anchors.md §2. Output is the pre-scan grid (line × sample), plus ground truth
// (tissue, organ, transmitted intensity) for the success check only.
#pragma once

#include <cstdint>
#include <vector>

#include "sim/geometry.h"
#include "sim/world.h"

namespace russ::sim {

struct ProbeSpec {
  int lines = 128;
  int samples = 256;
  double fov_rad = 70.0 * 3.14159265358979 / 180.0;
  double radius_m = 0.05;       // radius of curvature of the array
  double depth_m = 0.16;
  double freq_mhz = 3.5;
  double dynamic_range_db = 50;
  double tgc_db_per_cm = 4.5;   // compensates ≈0.65 dB/cm/MHz soft tissue two-way

  double line_angle(int i) const { return (double(i) / (lines - 1) - 0.5) * fov_rad; }
  double sample_depth(int k) const { return (k + 0.5) * depth_m / samples; }
};

// Probe pose convention (world frame): columns of R are x = array direction (image lateral, +x = last
// scanline), y = elevation, z = probe axis pointing into the body; t = centre of the convex face.
struct SimFrame {
  ProbeSpec spec;
  std::vector<float> bmode;         // lines × samples, line-major, display values in [0, 1]
  std::vector<uint8_t> tissue;      // ground truth tissue per sample
  std::vector<uint8_t> organ;       // ground truth organ per sample
  std::vector<float> transmit;   // two-way transmitted intensity after TGC, linear (shadow ≪ 1e-3 = -30 dB)
  std::vector<uint8_t> line_contact;  // 1 if the scanline's element is coupled to the skin
  Rigid probe_pose;                 // world pose the frame was taken at
  double time_s = 0;
  double force_n = 0;

  float at(int line, int sample) const { return bmode[size_t(line) * spec.samples + sample]; }
  size_t index(int line, int sample) const { return size_t(line) * spec.samples + sample; }
  // World position of a pre-scan sample (at the time of the frame).
  Vec3 sample_position(int line, int sample) const;
};

// Renders one frame of the world at time world.time() with the probe at `probe_pose` pressed with `force_n`.
SimFrame render_frame(const World& world, const Rigid& probe_pose, double force_n, const ProbeSpec& spec = {});

// Ground-truth visibility of one organ in a frame: in-plane cross-section (mm²) inside the fan, the part
// of it that is unshadowed and coupled, and the organ's lateral centroid (mm from the centre line, +x side).
struct OrganSection {
  double area_mm2 = 0;
  double visible_mm2 = 0;
  double lateral_mm = 0;
  double depth_mm = 0;
};
OrganSection organ_section(const SimFrame& f, Organ o);

}  // namespace russ::sim
