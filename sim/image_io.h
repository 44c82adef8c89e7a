// Image output of the simulator: scan conversion of pre-scan frames into the familiar fan (OpenCV remap),
// PNG writing, and a colour depth image. Only for people and docs; the tools work on the pre-scan grid.
#pragma once

#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "sim/ultrasound.h"
#include "sim/rgbd.h"

namespace russ::sim {

// Fan image (8-bit grey), `width` pixels wide, 0.25 mm per pixel at the default width for 16 cm depth.
cv::Mat scan_convert(const std::vector<float>& prescan, const ProbeSpec& spec, int width = 480);
cv::Mat scan_convert(const SimFrame& f, int width = 480);
// Pre-scan values (lines × samples) as an 8-bit image with samples down, lines across.
cv::Mat prescan_image(const std::vector<float>& values, const ProbeSpec& spec);
cv::Mat depth_colormap(const DepthImage& d);
// Writes a PNG; throws russ::Error naming the path if it cannot.
void write_png(const std::string& path, const cv::Mat& img);

}  // namespace russ::sim
