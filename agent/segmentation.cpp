// Image-processing organ segmentation on pre-scan ultrasound frames (see segmentation.h).
#include "agent/segmentation.h"

#include <cmath>
#include <map>
#include <set>

#include <opencv2/imgproc.hpp>

#include "common/error.h"

namespace russ::rt {

OrganAppearance organ_appearance(const std::string& o) {
  OrganAppearance a;
  auto anechoic = [&](double amin, double amax, double dmin, double dmax) {
    a.lo = 0, a.hi = 0.12, a.anechoic = true, a.min_noise_fraction = 0.7;
    a.min_area_mm2 = amin, a.max_area_mm2 = amax, a.min_depth_mm = dmin, a.max_depth_mm = dmax;
  };
  auto band = [&](double lo, double hi, double amin, double amax, double dmin, double dmax) {
    a.lo = lo, a.hi = hi, a.min_area_mm2 = amin, a.max_area_mm2 = amax, a.min_depth_mm = dmin, a.max_depth_mm = dmax;
  };
  // The gallbladder and the portal vein lie in front of the great vessels; the aorta and the IVC lie directly
  // on the vertebral bodies (a bright surface with a shadow a few millimetres beneath them).
  if (o == "gallbladder") anechoic(120, 5000, 20, 140), a.off_spine = true;
  else if (o == "bladder") anechoic(400, 15000, 10, 130);
  else if (o == "aorta" || o == "ivc") anechoic(50, 4000, 30, 150);
  else if (o == "portal_vein") anechoic(15, 2500, 20, 150), a.off_spine = true, a.max_thickness_mm = 18;
  else if (o == "common_iliac_artery") anechoic(15, 2500, 20, 150);
  // Kidney: cortex in the hypoechoic band, the bright sinus filled in; parenchyma is a solid with speckle on
  // all but a few of its samples (at most 21 % at the noise floor over the kidney sections of 120 flank
  // examinations, docs/notes/issue-3.md session 8); it is outlined by its perirenal fat: at least an 8 dB
  // step (0.16 of the 50 dB display) across its border, more than any soft-tissue interface without fat.
  else if (o == "kidney")
    band(0.14, 0.36, 400, 9000, 25, 150), a.fill_holes = true, a.max_noise_fraction = 0.25, a.min_border_contrast = 0.16;
  else if (o == "liver") band(0.33, 0.48, 1000, 40000, 10, 150);
  else if (o == "spleen") band(0.37, 0.53, 400, 15000, 15, 150);
  else if (o == "pancreas") band(0.52, 0.68, 60, 4000, 30, 150);
  else if (o == "stomach" || o == "sigmoid_colon") band(0.12, 0.30, 40, 4000, 10, 110), a.max_noise_fraction = 0.4, a.echogenic_centre = true;
  else if (o == "appendix")
    band(0.12, 0.30, 8, 1500, 10, 90), a.max_noise_fraction = 0.4, a.echogenic_centre = true, a.smooth_lines = 3, a.smooth_samples = 5;
  else if (o == "hepatorenal_recess" || o == "splenorenal_recess") band(0.60, 0.80, 20, 3000, 20, 150);
  else if (o == "lumbar_spine" || o == "thoracic_spine" || o == "sacrum") band(0.72, 1.01, 8, 3000, 8, 110), a.bone = true;
  else fail("segmentation: no appearance model for organ '" + o + "'");
  return a;
}

std::vector<Detection> segment_candidates(const UltrasoundFrame& f, const std::string& organ) {
  const OrganAppearance ap = organ_appearance(organ);
  const int N = f.lines, S = f.samples;
  cv::Mat img(S, N, CV_32F);
  for (int i = 0; i < N; ++i)
    for (int k = 0; k < S; ++k) img.at<float>(k, i) = f.at(i, k);
  cv::Mat sm;
  cv::blur(img, sm, cv::Size(ap.smooth_lines, ap.smooth_samples));
  const double dr_mm = f.depth_m * 1e3 / S;
  const int near = int(10.0 / dr_mm);  // the first centimetre is skin and ring-down
  // Where each scanline's signal ends (deepest tissue-level sample) and whether it ends under a bright reflector.
  std::vector<int> signal_end(N, 0);
  int shadowed = 0;
  for (int i = 0; i < N; ++i) {
    int last = 0;
    for (int k = 0; k < S; ++k)
      if (sm.at<float>(k, i) > 0.12f) last = k;
    signal_end[i] = last;
    bool bright_above = false;
    for (int k = std::max(0, last - int(12 / dr_mm)); k <= last; ++k) bright_above |= sm.at<float>(k, i) > 0.7f;
    if (last < int(0.6 * S) && (bright_above || last < near + 5)) ++shadowed;
  }
  // Uncoupled scanlines (an air gap under that part of the face: lens ring-down, then nothing) carry no
  // echo beyond the first centimetres. The smoothing spreads their neighbours' tissue into them, which would
  // read as dark "fluid" with tissue beneath; they and the lines the 5-wide blur mixes with them are not
  // segmented.
  std::vector<char> blank(N, 0), usable(N, 1);
  const int ring_end = int(20 / dr_mm);
  for (int i = 0; i < N; ++i) {
    bool echo = false;
    for (int k = ring_end; k < S && !echo; ++k) echo = img.at<float>(k, i) > 0.12f;
    blank[i] = !echo;
  }
  for (int i = 0; i < N; ++i)
    for (int j = std::max(0, i - 2); j <= std::min(N - 1, i + 2); ++j)
      if (blank[j]) usable[i] = 0;
  cv::Mat mask(S, N, CV_8U, cv::Scalar(0));
  const int below = int(20 / dr_mm);
  // A dark acoustic shadow in the 2 cm beneath sample k (what makes a bright echo a bone surface).
  auto shadow_beneath = [&](int i, int k) {
    double m = 0;
    int c = 0;
    for (int q = k + 6; q < std::min(S, k + 6 + below); ++q) m += sm.at<float>(q, i), ++c;
    return c > 0 && m / c < 0.15;
  };
  // Where each scanline first meets a strong reflector with a shadow beneath (bone or gas): anything
  // deeper on that line is shadow or reverberation, never fluid — the black bands between a gas pocket's
  // reverberation lines would otherwise read as anechoic fluid with "tissue" beneath it.
  std::vector<int> shadow_start(N, S);
  if (ap.anechoic)
    for (int i = 0; i < N; ++i)
      for (int k = near; k < S; ++k)
        if (img.at<float>(k, i) >= 0.7f && shadow_beneath(i, k)) {
          shadow_start[i] = k;
          break;
        }
  for (int i = 0; i < N; ++i)
    for (int k = near; k < S; ++k) {
      // Bone surfaces are one or two samples thick: threshold them before smoothing.
      const float v = ap.bone ? img.at<float>(k, i) : sm.at<float>(k, i);
      bool in = v >= ap.lo && v <= ap.hi;
      if (ap.anechoic) in = in && k + 4 < signal_end[i] && k < shadow_start[i];
      else if (ap.bone) in = in && shadow_beneath(i, k);
      else in = in && k <= signal_end[i];
      if (in && usable[i]) mask.at<uint8_t>(k, i) = 255;
    }
  const cv::Mat k3 = cv::getStructuringElement(cv::MORPH_RECT, cv::Size(3, 3));
  if (!ap.bone) cv::morphologyEx(mask, mask, cv::MORPH_OPEN, k3);
  cv::morphologyEx(mask, mask, cv::MORPH_CLOSE, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(5, 7)));
  if (ap.fill_holes) {
    cv::Mat inv = 255 - mask, flood = inv.clone();
    cv::floodFill(flood, cv::Point(0, S - 1), cv::Scalar(0));
    cv::floodFill(flood, cv::Point(0, 0), cv::Scalar(0));
    mask |= flood;  // holes = inverted pixels not reachable from the border
  }
  cv::Mat labels;
  const int n = cv::connectedComponents(mask, labels, 8, CV_32S);
  struct Acc {
    double area = 0, lat = 0, dep = 0, li = 0, ki = 0, noise = 0;
    Vec3 pos = Vec3::Zero();
  };
  std::vector<Acc> acc(n);
  // A bone surface: a bright sample with a dark shadow beneath it.
  auto bone_at = [&](int i, int k) { return img.at<float>(k, i) >= 0.7f && shadow_beneath(i, k); };
  // Bone surfaces of the frame in image-plane millimetres (x lateral, z along the centre line).
  const double dth = f.fov_rad / (N - 1);
  auto plane_mm = [&](int i, int k) {
    const double r = f.radius_m * 1e3 + (k + 0.5) * dr_mm, th = f.line_angle(i);
    return std::pair<double, double>(r * std::sin(th), r * std::cos(th));
  };
  std::vector<std::pair<double, double>> bone_px;
  if (ap.off_spine)
    for (int i = 0; i < N; ++i)
      for (int k = near; k < S; ++k)
        if (bone_at(i, k)) bone_px.push_back(plane_mm(i, k));
  // Fluid within 25 mm of a deeper bone surface: where the aorta and the IVC lie, on or beside the
  // vertebral bodies. A small component touching that zone is such a vessel; a large one (more than any
  // great-vessel cross-section) is an organ merged with a vessel, and only its part outside the zone counts.
  auto near_bone = [&](int i, int k) {
    if (bone_px.empty()) return false;
    const auto [x, z] = plane_mm(i, k);
    for (const auto& [bx, bz] : bone_px)
      if (bz > z && (bx - x) * (bx - x) + (bz - z) * (bz - z) < 25.0 * 25.0) return true;
    return false;
  };
  // Raw display value of "no echo": fluid without scatterers, a shadow or an uncoupled line (speckle of any
  // tissue, even hypoechoic cartilage or gut wall, lies above it in all but a few per cent of its samples).
  constexpr float kNoiseLevel = 0.05f;
  std::vector<Acc> far(n);
  std::vector<double> near_area(n, 0.0);
  for (int i = 0; i < N; ++i) {
    const double th = f.line_angle(i);
    for (int k = near; k < S; ++k) {
      const int l = labels.at<int>(k, i);
      if (l == 0) continue;
      const double r = f.radius_m * 1e3 + (k + 0.5) * dr_mm;
      const double a = r * dth * dr_mm;
      const Vec3 p = f.position(i, k);
      for (Acc* c : {&acc[l], ap.off_spine && near_bone(i, k) ? nullptr : &far[l]}) {
        if (!c) continue;
        c->area += a;
        c->lat += a * r * std::sin(th);
        c->dep += a * (r * std::cos(th) - f.radius_m * 1e3);
        c->pos += a * p;
        c->li += a * i, c->ki += a * k;
        if (img.at<float>(k, i) < kNoiseLevel) c->noise += a;
      }
    }
  }
  for (int l = 1; l < n; ++l) near_area[l] = acc[l].area - far[l].area;
  // Step across each component's border (min_border_contrast): at every border pixel, the smoothed value just
  // beyond the smoothing box outside the component minus the value as far inside it. Border on the edges of
  // the field, beside unusable lines, beyond the end of the signal or against something darker than the band
  // (a shadow, fluid, no echo) says nothing about the organ's own outline and is not measured.
  std::vector<double> step_sum(n, 0.0);
  std::vector<int> step_n(n, 0);
  if (ap.min_border_contrast > 0) {
    const int oi = ap.smooth_lines / 2 + 1, ok = ap.smooth_samples / 2 + 2;
    const int dirs[4][2] = {{1, 0}, {-1, 0}, {0, 1}, {0, -1}};
    for (int i = 0; i < N; ++i)
      for (int k = near; k < S; ++k) {
        const int l = labels.at<int>(k, i);
        if (l == 0) continue;
        for (const auto& dd : dirs) {
          const int ni = i + dd[0], nk = k + dd[1];
          if (ni < 0 || ni >= N || nk < near || nk >= S || labels.at<int>(nk, ni) == l) continue;
          const int xi = i + dd[0] * oi, xk = k + dd[1] * ok;
          if (xi < 0 || xi >= N || xk < near || xk >= S || !usable[xi] || xk > signal_end[xi]) continue;
          const float outside = sm.at<float>(xk, xi);
          if (outside < ap.lo) continue;
          const int yi = i - dd[0] * oi, yk = k - dd[1] * ok;
          const bool in = yi >= 0 && yi < N && yk >= near && yk < S && labels.at<int>(yk, yi) == l;
          step_sum[l] += outside - (in ? sm.at<float>(yk, yi) : sm.at<float>(k, i));
          ++step_n[l];
        }
      }
  }
  // Local thickness of each component: the largest, over its pixels, of the shorter of the radial and the
  // lateral run through the pixel (a tube of diameter d gives about d, or d·√2 when cut diagonally).
  std::vector<double> thickness(n, 0.0);
  if (ap.max_thickness_mm < 1e8) {
    cv::Mat radial(S, N, CV_32F, cv::Scalar(0)), lateral(S, N, CV_32F, cv::Scalar(0));
    for (int i = 0; i < N; ++i)
      for (int k = near; k < S;) {
        const int l = labels.at<int>(k, i);
        int e = k + 1;
        while (e < S && labels.at<int>(e, i) == l) ++e;
        if (l != 0)
          for (int q = k; q < e; ++q) radial.at<float>(q, i) = float((e - k) * dr_mm);
        k = e;
      }
    for (int k = near; k < S; ++k) {
      const double step = (f.radius_m * 1e3 + (k + 0.5) * dr_mm) * dth;
      for (int i = 0; i < N;) {
        const int l = labels.at<int>(k, i);
        int e = i + 1;
        while (e < N && labels.at<int>(k, e) == l) ++e;
        if (l != 0)
          for (int q = i; q < e; ++q) lateral.at<float>(k, q) = float((e - i) * step);
        i = e;
      }
    }
    for (int i = 0; i < N; ++i)
      for (int k = near; k < S; ++k) {
        const int l = labels.at<int>(k, i);
        if (l != 0) thickness[l] = std::max(thickness[l], double(std::min(radial.at<float>(k, i), lateral.at<float>(k, i))));
      }
  }
  constexpr double kMaxVesselSection = 600;  // mm²: the IVC (2.4 × 1.6 cm) or the aorta cut obliquely
  std::vector<Detection> out;
  for (int l = 1; l < n; ++l) {
    if (near_area[l] > 1e-9 && acc[l].area <= kMaxVesselSection) continue;  // a great vessel
    if (thickness[l] > ap.max_thickness_mm) continue;                       // too wide for the vessel
    const Acc& c = near_area[l] > 1e-9 ? far[l] : acc[l];
    const double step = step_n[l] > 0 ? step_sum[l] / step_n[l] : 0;
    if (ap.min_border_contrast > 0 && step < ap.min_border_contrast) continue;  // not outlined
    if (c.area < ap.min_area_mm2 || c.area > ap.max_area_mm2) continue;
    if (c.noise < ap.min_noise_fraction * c.area || c.noise > ap.max_noise_fraction * c.area) continue;
    const double dep = c.dep / c.area, lat = c.lat / c.area;
    if (dep < ap.min_depth_mm || dep > ap.max_depth_mm) continue;
    const int cl = int(std::lround(c.li / c.area)), ck = int(std::lround(c.ki / c.area));
    if (ap.echogenic_centre) {
      double m = 0;
      int cnt = 0;
      for (int i = std::max(0, cl - 1); i <= std::min(N - 1, cl + 1); ++i)
        for (int k = std::max(0, ck - 2); k <= std::min(S - 1, ck + 2); ++k) m += img.at<float>(k, i), ++cnt;
      if (m / cnt < kNoiseLevel) continue;
    }
    Detection d;
    d.found = true;
    d.score = c.area - 4.0 * c.area * std::abs(lat) / 100.0;  // prefer large, then central
    d.area_mm2 = c.area;
    d.lateral_mm = lat;
    d.depth_mm = dep;
    d.shadowed_fraction = double(shadowed) / N;
    d.position = c.pos / c.area;
    d.line = cl, d.sample = ck;
    d.noise_fraction = c.noise / c.area;
    d.border_contrast = step;
    out.push_back(d);
  }
  std::stable_sort(out.begin(), out.end(), [](const Detection& x, const Detection& y) { return x.score > y.score; });
  if (out.empty()) {  // still report the frame's shadowing
    Detection none;
    none.shadowed_fraction = double(shadowed) / N;
    out.push_back(none);
  }
  return out;
}

Detection segment_organ(const UltrasoundFrame& f, const std::string& organ) { return segment_candidates(f, organ).front(); }

std::vector<Detection> track_detections(const std::vector<std::vector<Detection>>& frames, const TrackParams& p) {
  // Union–find over the candidates: two candidates in frames at most max_gap + 1 apart are linked when their
  // 3-D centroids are within link_m of each other; a track's length is the number of distinct frames it spans.
  std::vector<std::pair<int, int>> id;  // (frame, candidate)
  std::vector<std::vector<int>> index(frames.size());
  for (size_t j = 0; j < frames.size(); ++j)
    for (size_t c = 0; c < frames[j].size(); ++c)
      if (frames[j][c].found) index[j].push_back(int(id.size())), id.push_back({int(j), int(c)});
  std::vector<int> parent(id.size());
  for (size_t i = 0; i < parent.size(); ++i) parent[i] = int(i);
  auto root = [&](int x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  };
  for (size_t j = 0; j < frames.size(); ++j)
    for (size_t k = j + 1; k < frames.size() && k <= j + 1 + size_t(p.max_gap); ++k)
      for (int a : index[j])
        for (int b : index[k]) {
          const Detection& da = frames[j][size_t(id[a].second)];
          const Detection& db = frames[k][size_t(id[b].second)];
          if ((da.position - db.position).norm() <= p.link_m) parent[root(a)] = root(b);
        }
  std::map<int, std::set<int>> span;
  for (size_t i = 0; i < id.size(); ++i) span[root(int(i))].insert(id[i].first);
  std::vector<Detection> best(frames.size());
  for (size_t j = 0; j < frames.size(); ++j) {
    if (!frames[j].empty()) best[j].shadowed_fraction = frames[j].front().shadowed_fraction;
    for (int a : index[j]) {  // candidates are sorted best first
      if (int(span[root(a)].size()) < p.min_frames) continue;
      best[j] = frames[j][size_t(id[a].second)];
      break;
    }
  }
  return best;
}

}  // namespace russ::rt
