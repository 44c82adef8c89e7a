// Image-processing organ segmentation on pre-scan ultrasound frames (see segmentation.h).
#include "runtime/segmentation.h"

#include <cmath>

#include <opencv2/imgproc.hpp>

#include "common/error.h"

namespace russ::rt {

OrganAppearance organ_appearance(const std::string& o) {
  OrganAppearance a;
  auto anechoic = [&](double amin, double amax, double dmin, double dmax) {
    a.lo = 0, a.hi = 0.12, a.anechoic = true;
    a.min_area_mm2 = amin, a.max_area_mm2 = amax, a.min_depth_mm = dmin, a.max_depth_mm = dmax;
  };
  auto band = [&](double lo, double hi, double amin, double amax, double dmin, double dmax) {
    a.lo = lo, a.hi = hi, a.min_area_mm2 = amin, a.max_area_mm2 = amax, a.min_depth_mm = dmin, a.max_depth_mm = dmax;
  };
  if (o == "gallbladder") anechoic(120, 5000, 20, 140);
  else if (o == "bladder") anechoic(400, 15000, 10, 130);
  else if (o == "aorta" || o == "ivc") anechoic(50, 4000, 30, 150);
  else if (o == "portal_vein" || o == "common_iliac_artery") anechoic(15, 2500, 20, 150);
  else if (o == "kidney") band(0.14, 0.36, 400, 9000, 25, 150), a.fill_holes = true;
  else if (o == "liver") band(0.33, 0.48, 1000, 40000, 10, 150);
  else if (o == "spleen") band(0.37, 0.53, 400, 15000, 15, 150);
  else if (o == "pancreas") band(0.52, 0.68, 60, 4000, 30, 150);
  else if (o == "stomach" || o == "sigmoid_colon") band(0.12, 0.30, 40, 4000, 10, 110);
  else if (o == "appendix") band(0.12, 0.30, 8, 1500, 10, 90);
  else if (o == "hepatorenal_recess" || o == "splenorenal_recess") band(0.60, 0.80, 20, 3000, 20, 150);
  else if (o == "lumbar_spine" || o == "thoracic_spine" || o == "sacrum") band(0.72, 1.01, 8, 3000, 8, 110), a.bone = true;
  else fail("segmentation: no appearance model for organ '" + o + "'");
  return a;
}

Detection segment_organ(const UltrasoundFrame& f, const std::string& organ) {
  const OrganAppearance ap = organ_appearance(organ);
  const int N = f.lines, S = f.samples;
  cv::Mat img(S, N, CV_32F);
  for (int i = 0; i < N; ++i)
    for (int k = 0; k < S; ++k) img.at<float>(k, i) = f.at(i, k);
  cv::Mat sm;
  cv::blur(img, sm, cv::Size(5, 9));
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
  cv::Mat mask(S, N, CV_8U, cv::Scalar(0));
  const int below = int(20 / dr_mm);
  for (int i = 0; i < N; ++i)
    for (int k = near; k < S; ++k) {
      // Bone surfaces are one or two samples thick: threshold them before smoothing.
      const float v = ap.bone ? img.at<float>(k, i) : sm.at<float>(k, i);
      bool in = v >= ap.lo && v <= ap.hi;
      if (ap.anechoic) in = in && k + 4 < signal_end[i];
      else if (ap.bone) {
        double m = 0;
        int c = 0;
        for (int q = k + 6; q < std::min(S, k + 6 + below); ++q) m += sm.at<float>(q, i), ++c;
        in = in && c > 0 && m / c < 0.15;
      } else in = in && k <= signal_end[i];
      if (in) mask.at<uint8_t>(k, i) = 255;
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
    double area = 0, lat = 0, dep = 0;
    Vec3 pos = Vec3::Zero();
  };
  std::vector<Acc> acc(n);
  const double dth = f.fov_rad / (N - 1);
  for (int i = 0; i < N; ++i) {
    const double th = f.line_angle(i);
    for (int k = near; k < S; ++k) {
      const int l = labels.at<int>(k, i);
      if (l == 0) continue;
      const double r = f.radius_m * 1e3 + (k + 0.5) * dr_mm;
      const double a = r * dth * dr_mm;
      acc[l].area += a;
      acc[l].lat += a * r * std::sin(th);
      acc[l].dep += a * (r * std::cos(th) - f.radius_m * 1e3);
      acc[l].pos += a * f.position(i, k);
    }
  }
  Detection best;
  best.shadowed_fraction = double(shadowed) / N;
  double best_score = -1e300;
  for (int l = 1; l < n; ++l) {
    const Acc& c = acc[l];
    if (c.area < ap.min_area_mm2 || c.area > ap.max_area_mm2) continue;
    const double dep = c.dep / c.area, lat = c.lat / c.area;
    if (dep < ap.min_depth_mm || dep > ap.max_depth_mm) continue;
    const double score = c.area - 4.0 * c.area * std::abs(lat) / 100.0;  // prefer large, then central
    if (score > best_score) {
      best_score = score;
      best.found = true;
      best.area_mm2 = c.area;
      best.lateral_mm = lat;
      best.depth_mm = dep;
      best.position = c.pos / c.area;
    }
  }
  return best;
}

}  // namespace russ::rt
