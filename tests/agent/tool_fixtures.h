// Shared by the runtime tests that drive the tools: the catalog of the default handbook, a call builder and
// the RGB-D capture every plan starts from.
#pragma once

#include <string>

#include <nlohmann/json.hpp>

#include "reward/catalog.h"
#include "reward/tool_call.h"

namespace russ::rt::tooltest {

inline const ToolCatalog& catalog() {
  static const ToolCatalog c = ToolCatalog::load(std::string(RUSS_DEFAULT_HANDBOOK) + "/tools.json");
  return c;
}
inline ToolCall call(const std::string& name, nlohmann::json args) { return ToolCall{name, std::move(args)}; }
inline const nlohmann::json& capture_args() {
  static const nlohmann::json j = {{"target", "pose"}, {"pose", "rgbd_overview"}, {"purpose", "rgbd_capture"}, {"speed_mm_s", 40}};
  return j;
}

}  // namespace russ::rt::tooltest
