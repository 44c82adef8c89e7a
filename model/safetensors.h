// safetensors: the header parser/validator and the byte-level writer, torch-free. The rules are those of
// huggingface/safetensors tensor.rs: u64 little-endian header length, a JSON object header (space padded), tensors
// that tile the byte buffer exactly (no gaps, no overlaps, sizes = prod(shape) * dtype size), and a file that
// ends where the buffer ends. Every violation is a russ::Error naming the file and the tensor.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

namespace russ::model {

struct SafetensorsEntry {
  std::string name;
  std::string dtype;  // "F32", "BF16", "F16", ... as in the file
  std::vector<int64_t> shape;
  uint64_t begin = 0;  // offsets relative to the start of the byte buffer; end is one past the last byte
  uint64_t end = 0;
};

struct SafetensorsHeader {
  std::vector<SafetensorsEntry> tensors;  // in file order of their data
  std::map<std::string, std::string> metadata;
  uint64_t data_start = 0;  // file offset of the byte buffer (8 + header length)
};

// Bytes per element of a safetensors dtype string, 0 for unknown or sub-byte dtypes.
int safetensors_dtype_size(const std::string& dtype);
// Parses and validates the header of a whole file held in `data[0..size)`; `path` is used in errors.
SafetensorsHeader parse_safetensors_header(const char* data, uint64_t size, const std::string& path);

// One tensor to write: raw little-endian row-major bytes.
struct SafetensorsBlob {
  std::string name;
  std::string dtype;
  std::vector<int64_t> shape;
  const void* data = nullptr;
  uint64_t bytes = 0;
};
// Serialises tensors (ordered by dtype size descending, then name, as the reference writer does) with the header
// padded to a multiple of 8 so every tensor is aligned.
std::string serialize_safetensors(std::vector<SafetensorsBlob> blobs, const std::map<std::string, std::string>& metadata);

}  // namespace russ::model
