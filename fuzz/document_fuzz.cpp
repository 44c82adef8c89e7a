// libFuzzer harness: the JSON / YAML document reader (common/source_map.h) on any bytes; the first byte picks
// the format. A reader may refuse its input only with russ::Error; any other exception, a crash or a hang is a
// finding. Accepted documents must survive what every later stage does with them (copy, dump, compare).
#include <cstdint>
#include <string>

#include "common/json_util.h"
#include "common/source_map.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size == 0) return 0;
  const std::string text(reinterpret_cast<const char*>(data) + 1, size - 1);
  try {
    const russ::Document d = (data[0] & 1) ? russ::parse_yaml_document(text, "fuzz.yaml") : russ::parse_json_document(text, "fuzz.json");
    const nlohmann::json copy = d.value;
    (void)russ::json_equal(copy, d.value);
    (void)russ::json_compact(copy);
    (void)d.at("/a/0");
  } catch (const russ::Error&) {
  }
  return 0;
}
