// Scan conversion and PNG output for simulator frames.
#include "sim/image_io.h"

#include <cmath>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "common/error.h"

namespace russ::sim {

cv::Mat prescan_image(const std::vector<float>& values, const ProbeSpec& spec) {
  cv::Mat m(spec.samples, spec.lines, CV_8U);
  for (int i = 0; i < spec.lines; ++i)
    for (int k = 0; k < spec.samples; ++k)
      m.at<uint8_t>(k, i) = uint8_t(std::clamp(values[size_t(i) * spec.samples + k], 0.f, 1.f) * 255.f + 0.5f);
  return m;
}

cv::Mat scan_convert(const std::vector<float>& prescan, const ProbeSpec& spec, int width) {
  const double R = spec.radius_m, D = spec.depth_m, half = 0.5 * spec.fov_rad;
  const double xmax = (R + D) * std::sin(half);
  const double ymin = R * std::cos(half), ymax = R + D;
  const double mpp = 2 * xmax / width;  // metres per pixel
  const int height = int(std::ceil((ymax - ymin) / mpp));
  cv::Mat mapx(height, width, CV_32F), mapy(height, width, CV_32F);
  for (int r = 0; r < height; ++r)
    for (int c = 0; c < width; ++c) {
      const double x = -xmax + (c + 0.5) * mpp, y = ymin + (r + 0.5) * mpp;
      const double rho = std::hypot(x, y), th = std::atan2(x, y);
      mapx.at<float>(r, c) = float((th / spec.fov_rad + 0.5) * (spec.lines - 1));
      mapy.at<float>(r, c) = float((rho - R) / D * spec.samples - 0.5);
    }
  cv::Mat pre = prescan_image(prescan, spec), out;
  cv::remap(pre, out, mapx, mapy, cv::INTER_LINEAR, cv::BORDER_CONSTANT, cv::Scalar(0));
  return out;
}

cv::Mat scan_convert(const SimFrame& f, int width) { return scan_convert(f.bmode, f.spec, width); }

cv::Mat depth_colormap(const DepthImage& d) {
  cv::Mat m(d.spec.height, d.spec.width, CV_8U, cv::Scalar(0));
  float lo = 1e9f, hi = 0;
  for (float z : d.depth)
    if (z > 0) lo = std::min(lo, z), hi = std::max(hi, z);
  for (int v = 0; v < d.spec.height; ++v)
    for (int u = 0; u < d.spec.width; ++u) {
      const float z = d.depth[size_t(v) * d.spec.width + u];
      if (z > 0) m.at<uint8_t>(v, u) = uint8_t(255 - 235 * (z - lo) / std::max(1e-6f, hi - lo));
    }
  cv::Mat c;
  cv::applyColorMap(m, c, cv::COLORMAP_TURBO);
  cv::resize(c, c, cv::Size(), 4, 4, cv::INTER_NEAREST);
  return c;
}

void write_png(const std::string& path, const cv::Mat& img) {
  bool ok = false;
  try {
    ok = cv::imwrite(path, img);
  } catch (const cv::Exception& e) {
    fail("cannot write PNG '" + path + "': " + e.what(), "check that the directory exists and is writable");
  }
  if (!ok) fail("cannot write PNG '" + path + "'", "check that the directory exists and is writable");
}

}  // namespace russ::sim
