// Implementation of the report plots with OpenCV.
#include "eval/plots.h"

#include <algorithm>
#include <cmath>
#include <set>
#include <sstream>

#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "common/error.h"
#include "common/files.h"
#include "common/text.h"

namespace russ {

namespace {

void save_png(const std::string& path, const cv::Mat& img) {
  std::vector<uchar> buf;
  if (!cv::imencode(".png", img, buf)) fail(Location{path}, "PNG encoding failed");
  write_file_atomic(path, std::string(buf.begin(), buf.end()));
}

const cv::Scalar kColors[] = {{180, 119, 31}, {14, 127, 255}, {44, 160, 44}, {40, 39, 214}, {189, 103, 148}, {75, 86, 140}};

void text_at(cv::Mat& img, const std::string& s, cv::Point p, double scale = 0.45, cv::Scalar c = {30, 30, 30}, int thick = 1) {
  cv::putText(img, s, p, cv::FONT_HERSHEY_SIMPLEX, scale, c, thick, cv::LINE_AA);
}

std::string tick(double v) {
  char buf[32];
  if (std::fabs(v) >= 1000 || (std::fabs(v) < 0.01 && v != 0)) std::snprintf(buf, sizeof buf, "%.2g", v);
  else std::snprintf(buf, sizeof buf, "%.3g", v);
  return buf;
}

}  // namespace

void write_line_chart(const std::string& path, const std::string& title, const std::string& x_label, const std::vector<Series>& series) {
  const int W = 720, H = 420, L = 70, R = 20, T = 40, B = 50;
  cv::Mat img(H, W, CV_8UC3, cv::Scalar(255, 255, 255));
  double x0 = 1e300, x1 = -1e300, y0 = 1e300, y1 = -1e300;
  for (const auto& s : series)
    for (size_t i = 0; i < s.x.size() && i < s.y.size(); ++i) {
      if (!std::isfinite(s.y[i])) continue;
      x0 = std::min(x0, s.x[i]);
      x1 = std::max(x1, s.x[i]);
      y0 = std::min(y0, s.y[i]);
      y1 = std::max(y1, s.y[i]);
    }
  if (x0 > x1) { x0 = 0; x1 = 1; y0 = 0; y1 = 1; }
  if (x1 == x0) x1 = x0 + 1;
  if (y1 == y0) { y1 += 0.5; y0 -= 0.5; }
  const double pad = 0.05 * (y1 - y0);
  y0 -= pad;
  y1 += pad;
  auto px = [&](double x) { return L + static_cast<int>((x - x0) / (x1 - x0) * (W - L - R)); };
  auto py = [&](double y) { return H - B - static_cast<int>((y - y0) / (y1 - y0) * (H - T - B)); };
  cv::rectangle(img, {L, T}, {W - R, H - B}, {120, 120, 120}, 1);
  for (int i = 0; i <= 4; ++i) {
    const double yv = y0 + (y1 - y0) * i / 4.0, xv = x0 + (x1 - x0) * i / 4.0;
    cv::line(img, {L, py(yv)}, {W - R, py(yv)}, {230, 230, 230}, 1);
    text_at(img, tick(yv), {5, py(yv) + 4}, 0.4);
    text_at(img, tick(xv), {px(xv) - 12, H - B + 18}, 0.4);
  }
  text_at(img, title, {L, 25}, 0.6, {0, 0, 0}, 1);
  text_at(img, x_label, {W / 2 - 20, H - 12}, 0.45);
  for (size_t k = 0; k < series.size(); ++k) {
    const auto& s = series[k];
    const cv::Scalar c = kColors[k % 6];
    for (size_t i = 1; i < s.x.size() && i < s.y.size(); ++i)
      if (std::isfinite(s.y[i - 1]) && std::isfinite(s.y[i]))
        cv::line(img, {px(s.x[i - 1]), py(s.y[i - 1])}, {px(s.x[i]), py(s.y[i])}, c, 2, cv::LINE_AA);
    if (s.x.size() == 1) cv::circle(img, {px(s.x[0]), py(s.y[0])}, 3, c, -1);
    cv::line(img, {W - R - 170, T + 15 + 18 * static_cast<int>(k)}, {W - R - 150, T + 15 + 18 * static_cast<int>(k)}, c, 2);
    text_at(img, s.label, {W - R - 145, T + 19 + 18 * static_cast<int>(k)}, 0.42);
  }
  save_png(path, img);
}

void write_confusion_png(const std::string& path, const std::string& title,
                         const std::map<std::string, std::map<std::string, size_t>>& confusion) {
  std::vector<std::string> rows;
  std::set<std::string> cols_set;
  for (const auto& [r, row] : confusion) {
    rows.push_back(r);
    cols_set.insert(r);
    for (const auto& kv : row) cols_set.insert(kv.first);
  }
  std::vector<std::string> cols;
  for (const auto& r : rows) cols.push_back(r);
  for (const auto& c : cols_set)
    if (std::find(cols.begin(), cols.end(), c) == cols.end() && c != "NO_CALL" && c != "INVALID") cols.push_back(c);
  for (const char* special : {"INVALID", "NO_CALL"})
    if (cols_set.count(special)) cols.push_back(special);
  const int cell = 56, L = 150, T = 150;
  const int W = L + cell * static_cast<int>(cols.size()) + 20, H = T + cell * static_cast<int>(rows.size()) + 30;
  cv::Mat img(H, W, CV_8UC3, cv::Scalar(255, 255, 255));
  text_at(img, title, {10, 22}, 0.55, {0, 0, 0});
  text_at(img, "rows: reference, columns: predicted", {10, 42}, 0.4);
  for (size_t j = 0; j < cols.size(); ++j) {
    // vertical column labels: draw rotated text
    cv::Mat lab(24, T - 50, CV_8UC3, cv::Scalar(255, 255, 255));
    text_at(lab, cols[j], {2, 17}, 0.4);
    cv::Mat rot;
    cv::rotate(lab, rot, cv::ROTATE_90_COUNTERCLOCKWISE);
    rot.copyTo(img(cv::Rect(L + cell * static_cast<int>(j) + (cell - 24) / 2, 50, rot.cols, rot.rows)));
  }
  for (size_t i = 0; i < rows.size(); ++i) {
    text_at(img, rows[i], {5, T + cell * static_cast<int>(i) + cell / 2 + 4}, 0.42);
    const auto& row = confusion.at(rows[i]);
    size_t total = 0;
    for (const auto& kv : row) total += kv.second;
    for (size_t j = 0; j < cols.size(); ++j) {
      auto it = row.find(cols[j]);
      const size_t n = it == row.end() ? 0 : it->second;
      const double share = total ? static_cast<double>(n) / static_cast<double>(total) : 0.0;
      const cv::Rect r(L + cell * static_cast<int>(j), T + cell * static_cast<int>(i), cell - 2, cell - 2);
      const int shade = 255 - static_cast<int>(share * 200);
      cv::rectangle(img, r, rows[i] == cols[j] ? cv::Scalar(shade, 255, shade) : cv::Scalar(shade, shade, 255), -1);
      if (n) text_at(img, std::to_string(n), {r.x + 8, r.y + cell / 2 + 4}, 0.45, {0, 0, 0});
    }
  }
  save_png(path, img);
}

std::vector<std::string> plot_metrics_jsonl(const std::string& jsonl_path, const std::string& out_dir, const std::vector<std::string>& keys,
                                            const std::string& prefix) {
  std::istringstream in(read_file(jsonl_path));
  std::map<std::string, Series> by_key;
  std::string line;
  int lineno = 0;
  while (std::getline(in, line)) {
    ++lineno;
    if (text::trim(line).empty()) continue;
    nlohmann::json j;
    try {
      j = nlohmann::json::parse(line);
    } catch (const nlohmann::json::parse_error&) {
      fail(Location{jsonl_path, lineno}, "not a JSON object", "each metrics line must be one JSON object");
    }
    if (!j.contains("step") || !j["step"].is_number()) continue;
    for (const auto& k : keys)
      if (j.contains(k) && j[k].is_number()) {
        by_key[k].label = k;
        by_key[k].x.push_back(j["step"].get<double>());
        by_key[k].y.push_back(j[k].get<double>());
      }
  }
  std::vector<std::string> written;
  make_dirs(out_dir);
  for (const auto& k : keys) {
    auto it = by_key.find(k);
    if (it == by_key.end()) continue;
    std::string name = k;
    for (auto& c : name)
      if (c == '/') c = '_';
    const std::string path = out_dir + "/" + prefix + name + ".png";
    write_line_chart(path, prefix + k, "step", {it->second});
    written.push_back(path);
  }
  return written;
}

}  // namespace russ
