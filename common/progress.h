// Terminal progress bar for long work: "label [#####.....] 120/400 30% 12.3 it/s ETA 22s extra".
// Draws only when stderr is a terminal (or RUSS_PROGRESS=1); otherwise stays silent so logs stay clean.
#pragma once

#include <chrono>
#include <string>

namespace russ {

class ProgressBar {
 public:
  ProgressBar(std::string label, long total);
  ~ProgressBar();
  void update(long done, const std::string& extra = "");
  void finish(const std::string& extra = "");

 private:
  void draw(bool final);
  std::string label_;
  long total_;
  long done_ = 0;
  std::string extra_;
  bool enabled_;
  bool finished_ = false;
  std::chrono::steady_clock::time_point start_, last_draw_;
};

}  // namespace russ
