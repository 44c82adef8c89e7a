// libFuzzer harness: parse_response on any bytes, with the handbook's catalog. The parser never throws and returns
// only valid UTF-8, so the parsed response always dumps as strict JSON.
#include <cstdint>
#include <cstdlib>
#include <string>

#include "common/json_util.h"
#include "reward/protocol.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const russ::ToolCatalog catalog = russ::ToolCatalog::load(std::string(RUSS_FUZZ_HANDBOOK) + "/tools.json");
  const std::string text(reinterpret_cast<const char*>(data), size);
  const russ::ParsedResponse p = russ::parse_response(text, &catalog);  // an exception here aborts: a finding
  nlohmann::json out = {{"status", russ::parse_status_name(p.status)}, {"think", p.think}, {"error", p.error}, {"problems", p.problems}};
  if (p.call) out["call"] = p.call->to_json();
  out.dump();  // strict: throws (a finding) on ill-formed UTF-8
  if (p.call && !russ::parse_status_fatal(p.status) && p.call->arguments.is_object())
    (void)russ::parse_response(russ::render_tool_block(*p.call), &catalog);
  return 0;
}
