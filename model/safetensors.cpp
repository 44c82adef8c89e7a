// safetensors header validation and serialisation (see safetensors.h for the rules enforced).
#include "model/safetensors.h"

#include <algorithm>
#include <cstring>

#include <nlohmann/json.hpp>

#include "common/error.h"

namespace russ::model {
namespace {

constexpr uint64_t kMaxHeader = 100'000'000;

[[noreturn]] void bad(const std::string& path, const std::string& pointer, const std::string& what) {
  fail(Location{path, 0, 0, pointer}, "invalid safetensors file: " + what,
       "the file is truncated or was not written by a safetensors writer; re-export or re-download it");
}

}  // namespace

int safetensors_dtype_size(const std::string& d) {
  if (d == "F64" || d == "I64" || d == "U64" || d == "C64") return 8;
  if (d == "F32" || d == "I32" || d == "U32") return 4;
  if (d == "F16" || d == "BF16" || d == "I16" || d == "U16") return 2;
  if (d == "BOOL" || d == "U8" || d == "I8" || d == "F8_E5M2" || d == "F8_E4M3" || d == "F8_E8M0" ||
      d == "F8_E4M3FNUZ" || d == "F8_E5M2FNUZ")
    return 1;
  return 0;
}

SafetensorsHeader parse_safetensors_header(const char* data, uint64_t size, const std::string& path) {
  if (size < 8) bad(path, "", "only " + std::to_string(size) + " bytes; the 8-byte header length is missing");
  uint64_t n = 0;
  for (int i = 7; i >= 0; --i) n = (n << 8) | static_cast<unsigned char>(data[i]);
  if (n > kMaxHeader) bad(path, "", "header length " + std::to_string(n) + " exceeds the 100 MB limit");
  if (n > size - 8)
    bad(path, "", "header length " + std::to_string(n) + " runs past the end of the " + std::to_string(size) + "-byte file");
  if (n < 2 || data[8] != '{') bad(path, "", "the header does not start with '{'");
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(data + 8, data + 8 + n);
  } catch (const nlohmann::json::exception& e) {
    bad(path, "", std::string("the header is not valid JSON (") + e.what() + ")");
  }
  if (!j.is_object()) bad(path, "", "the header is not a JSON object");

  SafetensorsHeader h;
  h.data_start = 8 + n;
  for (auto it = j.begin(); it != j.end(); ++it) {
    const std::string ptr = "/" + it.key();
    if (it.key() == "__metadata__") {
      if (!it.value().is_object()) bad(path, ptr, "__metadata__ must be an object of strings");
      for (auto m = it.value().begin(); m != it.value().end(); ++m) {
        if (!m.value().is_string()) bad(path, ptr + "/" + m.key(), "metadata values must be strings");
        h.metadata[m.key()] = m.value().get<std::string>();
      }
      continue;
    }
    const auto& t = it.value();
    if (!t.is_object() || !t.contains("dtype") || !t.contains("shape") || !t.contains("data_offsets"))
      bad(path, ptr, "tensor entry needs dtype, shape and data_offsets");
    SafetensorsEntry e;
    e.name = it.key();
    if (!t["dtype"].is_string()) bad(path, ptr + "/dtype", "dtype must be a string");
    e.dtype = t["dtype"].get<std::string>();
    const int esize = safetensors_dtype_size(e.dtype);
    if (esize == 0) bad(path, ptr + "/dtype", "unsupported dtype '" + e.dtype + "'");
    if (!t["shape"].is_array()) bad(path, ptr + "/shape", "shape must be an array");
    uint64_t count = 1;
    for (const auto& d : t["shape"]) {
      if (!d.is_number_unsigned()) bad(path, ptr + "/shape", "dimensions must be non-negative integers");
      const uint64_t v = d.get<uint64_t>();
      if (v != 0 && count > (uint64_t(1) << 62) / v) bad(path, ptr + "/shape", "shape overflows");
      count *= v;
      e.shape.push_back(static_cast<int64_t>(v));
    }
    const auto& off = t["data_offsets"];
    if (!off.is_array() || off.size() != 2 || !off[0].is_number_unsigned() || !off[1].is_number_unsigned())
      bad(path, ptr + "/data_offsets", "data_offsets must be two non-negative integers");
    e.begin = off[0].get<uint64_t>();
    e.end = off[1].get<uint64_t>();
    if (e.end < e.begin) bad(path, ptr + "/data_offsets", "end offset is before the begin offset");
    if (count > UINT64_MAX / uint64_t(esize)) bad(path, ptr + "/shape", "shape overflows: its byte size exceeds 64 bits");
    if (e.end - e.begin != count * esize)
      bad(path, ptr + "/data_offsets",
          "tensor '" + e.name + "' spans " + std::to_string(e.end - e.begin) + " bytes but its shape and dtype need " +
              std::to_string(count * esize));
    h.tensors.push_back(std::move(e));
  }
  std::sort(h.tensors.begin(), h.tensors.end(), [](const SafetensorsEntry& a, const SafetensorsEntry& b) {
    return a.begin != b.begin ? a.begin < b.begin : a.end < b.end;
  });
  uint64_t cursor = 0;
  for (const auto& e : h.tensors) {
    if (e.begin != cursor)
      bad(path, "/" + e.name,
          "tensor '" + e.name + "' starts at byte " + std::to_string(e.begin) + " but the previous tensor ends at " +
              std::to_string(cursor) + (e.begin > cursor ? " (gap)" : " (overlap)"));
    cursor = e.end;
  }
  if (h.data_start + cursor != size)
    bad(path, "",
        "the tensors cover " + std::to_string(cursor) + " data bytes but the file holds " +
            std::to_string(size - h.data_start) + (h.data_start + cursor > size ? " (truncated)" : " (trailing bytes)"));
  return h;
}

std::string serialize_safetensors(std::vector<SafetensorsBlob> blobs, const std::map<std::string, std::string>& metadata) {
  std::sort(blobs.begin(), blobs.end(), [](const SafetensorsBlob& a, const SafetensorsBlob& b) {
    const int sa = safetensors_dtype_size(a.dtype), sb = safetensors_dtype_size(b.dtype);
    return sa != sb ? sa > sb : a.name < b.name;
  });
  nlohmann::json header = nlohmann::json::object();
  if (!metadata.empty()) header["__metadata__"] = metadata;
  uint64_t offset = 0;
  for (size_t i = 0; i < blobs.size(); ++i) {
    const auto& b = blobs[i];
    if (header.contains(b.name)) fail("duplicate tensor name '" + b.name + "' while writing safetensors");
    header[b.name] = {{"dtype", b.dtype}, {"shape", b.shape}, {"data_offsets", {offset, offset + b.bytes}}};
    offset += b.bytes;
  }
  std::string text = header.dump();
  while (text.size() % 8 != 0) text += ' ';
  std::string out;
  out.reserve(8 + text.size() + offset);
  const uint64_t n = text.size();
  for (int i = 0; i < 8; ++i) out += static_cast<char>((n >> (8 * i)) & 0xff);
  out += text;
  for (const auto& b : blobs) out.append(static_cast<const char*>(b.data), b.bytes);
  return out;
}

}  // namespace russ::model
