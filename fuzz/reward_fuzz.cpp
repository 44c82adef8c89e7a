// libFuzzer harness: the dense reward of any response text against two reference calls; never throws, and the
// breakdown always dumps as strict JSON with a reward in [-0.5, 1].
#include <cstdint>
#include <cstdlib>
#include <string>

#include "reward/dense_reward.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const russ::ToolCatalog catalog = russ::ToolCatalog::load(std::string(RUSS_FUZZ_HANDBOOK) + "/tools.json");
  static const russ::DenseArgumentReward reward(catalog);
  static const russ::ToolCall refs[] = {
      {"execute_robot", {{"target", "trajectory"}, {"purpose", "scan"}, {"speed_mm_s", 10}, {"force_n", 8}}},
      {"finish", {{"status", "success"}}},
  };
  const std::string text(reinterpret_cast<const char*>(data), size);
  for (const auto& ref : refs) {
    const russ::RewardBreakdown b = reward.score_text(ref, text);
    if (!(b.reward >= -0.5 && b.reward <= 1.0)) std::abort();
    b.to_json().dump();
  }
  return 0;
}
