// libFuzzer harness: the safetensors header parser (model/safetensors.h) on any bytes. It may refuse a file only
// with russ::Error; an accepted header's tensors must tile the buffer inside the file (checked here), and the
// writer must serialise what the parser accepted into a file the parser accepts again.
#include <cstdint>
#include <cstdlib>
#include <string>

#include "common/error.h"
#include "model/safetensors.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const char* bytes = reinterpret_cast<const char*>(data);
  russ::model::SafetensorsHeader h;
  try {
    h = russ::model::parse_safetensors_header(bytes, size, "fuzz.safetensors");
  } catch (const russ::Error&) {
    return 0;
  }
  std::vector<russ::model::SafetensorsBlob> blobs;
  for (const auto& e : h.tensors) {
    if (e.end < e.begin || h.data_start + e.end > size) std::abort();  // accepted a tensor outside the file
    blobs.push_back({e.name, e.dtype, e.shape, bytes + h.data_start + e.begin, e.end - e.begin});
  }
  const std::string again = russ::model::serialize_safetensors(blobs, h.metadata);
  try {
    const auto h2 = russ::model::parse_safetensors_header(again.data(), again.size(), "fuzz.rewritten.safetensors");
    if (h2.tensors.size() != h.tensors.size()) std::abort();
  } catch (const russ::Error&) {
    std::abort();  // the writer produced a file its own parser refuses
  }
  return 0;
}
