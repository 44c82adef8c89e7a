// PNG plots for reports (OpenCV drawing, no plotting library needed): line charts for training curves
// read from a metrics JSONL file, and the tool confusion-matrix heat map. Files are written atomically.
#pragma once

#include <map>
#include <string>
#include <vector>

namespace russ {

struct Series {
  std::string label;
  std::vector<double> x, y;
};

// A line chart with axes, ticks, a legend and a title.
void write_line_chart(const std::string& path, const std::string& title, const std::string& x_label,
                      const std::vector<Series>& series);

// Confusion matrix (rows: reference tool, columns: predicted), cells shaded by row share, counts printed.
void write_confusion_png(const std::string& path, const std::string& title,
                         const std::map<std::string, std::map<std::string, size_t>>& confusion);

// One chart per requested key of a metrics JSONL file (one object per line with "step" and numeric keys);
// keys missing from every line are skipped. Returns the paths written.
std::vector<std::string> plot_metrics_jsonl(const std::string& jsonl_path, const std::string& out_dir,
                                            const std::vector<std::string>& keys, const std::string& prefix);

}  // namespace russ
