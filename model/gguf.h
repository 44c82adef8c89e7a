// GGUF: the reader (versions 2 and 3: header, every metadata value type, tensor infos, alignment), ggml's
// dequantisation (F32, F16, BF16, Q8_0, Q4_0, Q4_1, Q5_0, Q5_1, Q4_K, Q5_K, Q6_K → float32, bit for bit as PyPI's
// gguf package) and the writer (F32, F16, Q8_0), torch-free. The file is memory-mapped; every count, size, offset
// and type is checked against the file's size before anything is allocated, so a truncated or lying file is a
// russ::Error naming the file, the key or tensor and the offset — never a crash or an allocation beyond the file.
// Format: ggml's docs/gguf.md. Mapping onto CausalLM (architectures, tensor names, Q/K permutation): gguf_model.h.
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

namespace russ::model {

enum class GgufType : uint32_t {  // metadata value types (gguf.md)
  Uint8 = 0, Int8 = 1, Uint16 = 2, Int16 = 3, Uint32 = 4, Int32 = 5, Float32 = 6, Bool = 7, String = 8, Array = 9,
  Uint64 = 10, Int64 = 11, Float64 = 12,
};
std::string gguf_type_name(GgufType t);

// One metadata value. Scalars are kept in the widest form of their kind; arrays of scalars are flattened into
// `ints` / `floats` / `strings` (elem_type says which), nested arrays into `items`.
struct GgufValue {
  GgufType type = GgufType::Uint8;
  GgufType elem_type = GgufType::Uint8;  // for arrays
  int64_t i = 0;      // integer and bool scalars (uint64 above 2^63 is refused)
  double f = 0.0;     // float scalars
  std::string s;      // string scalar
  std::vector<int64_t> ints;
  std::vector<double> floats;
  std::vector<std::string> strings;
  std::vector<GgufValue> items;  // arrays of arrays
  uint64_t count = 0;            // array length

  static GgufValue string(const std::string& s);
  static GgufValue u32(int64_t i);
  static GgufValue f32(double f);
  static GgufValue strings_array(std::vector<std::string> v);
};

// True for a path naming a .gguf file (by extension, or by its 'GGUF' magic); false for directories.
bool is_gguf_path(const std::string& path);

// ggml tensor types russ reads (values as in ggml.h).
enum class GgmlType : uint32_t {
  F32 = 0, F16 = 1, Q4_0 = 2, Q4_1 = 3, Q5_0 = 6, Q5_1 = 7, Q8_0 = 8, Q8_1 = 9, Q2_K = 10, Q3_K = 11, Q4_K = 12,
  Q5_K = 13, Q6_K = 14, Q8_K = 15, BF16 = 30,
};
std::string ggml_type_name(uint32_t t);
// Elements per block and bytes per block; false for a type russ cannot read.
bool ggml_type_block(uint32_t t, int64_t* block_elems, int64_t* block_bytes);

struct GgufTensorInfo {
  std::string name;
  std::vector<int64_t> dims;  // ggml order: dims[0] is the fastest-varying (row length); torch shape is reversed
  uint32_t type = 0;
  uint64_t offset = 0;  // relative to the data section
  uint64_t bytes = 0;   // computed from type and dims
  int64_t elements() const;
  std::vector<int64_t> torch_shape() const;  // dims reversed
};

class GgufFile {
 public:
  // Maps and parses `path`; throws russ::Error for anything the format or the checks refuse.
  static GgufFile open(const std::string& path);
  // Parses a file held in memory (tests, fuzzing); `where` names it in errors. The bytes must outlive the object.
  static GgufFile parse(const char* data, uint64_t size, const std::string& where);

  uint32_t version() const { return version_; }
  uint64_t alignment() const { return alignment_; }
  const std::string& path() const { return where_; }
  const std::vector<std::string>& keys() const { return key_order_; }  // metadata keys in file order
  const std::map<std::string, GgufValue>& metadata() const { return metadata_; }
  const std::vector<GgufTensorInfo>& tensors() const { return tensors_; }

  bool has(const std::string& key) const { return metadata_.count(key) > 0; }
  const GgufValue& at(const std::string& key) const;  // throws naming the key when absent
  // Typed accessors: throw naming the key when absent or of another kind; the *_or forms return a default when absent.
  std::string get_string(const std::string& key) const;
  int64_t get_int(const std::string& key) const;
  double get_float(const std::string& key) const;  // float or integer values
  bool get_bool(const std::string& key) const;
  std::string get_string_or(const std::string& key, const std::string& fallback) const;
  int64_t get_int_or(const std::string& key, int64_t fallback) const;
  double get_float_or(const std::string& key, double fallback) const;
  bool get_bool_or(const std::string& key, bool fallback) const;
  const std::vector<std::string>& get_strings(const std::string& key) const;
  const std::vector<int64_t>& get_ints(const std::string& key) const;

  const GgufTensorInfo* find_tensor(const std::string& name) const;  // nullptr when absent
  const char* tensor_data(const GgufTensorInfo& t) const;           // points into the mapping
  // Dequantises one tensor to float32, row-major in torch order (torch_shape()).
  std::vector<float> dequantize(const GgufTensorInfo& t) const;

 private:
  std::shared_ptr<void> mapping_;  // keeps the mmap (or nothing, for parse())
  const char* data_ = nullptr;
  uint64_t size_ = 0;
  uint64_t data_offset_ = 0;
  uint32_t version_ = 0;
  uint64_t alignment_ = 32;
  std::string where_;
  std::vector<std::string> key_order_;
  std::map<std::string, GgufValue> metadata_;
  std::vector<GgufTensorInfo> tensors_;
  std::map<std::string, size_t> index_;  // tensor name -> position in tensors_
};

// Dequantises `n` elements (a multiple of the type's block size) of type `type` from `src` into `dst`.
// Throws russ::Error for an unsupported type; `where` names the tensor.
void ggml_dequantize(uint32_t type, const char* src, int64_t n, float* dst, const std::string& where);
// Quantises float32 to Q8_0 exactly as ggml's reference quantize_row_q8_0 does (n a multiple of 32).
std::string ggml_quantize_q8_0(const float* src, int64_t n);
uint16_t float_to_half(float f);  // round to nearest even, as ggml's GGML_FP32_TO_FP16
float half_to_float(uint16_t h);

// The writer: metadata in the given order, tensors with data already encoded in their ggml type.
struct GgufWriteTensor {
  std::string name;
  std::vector<int64_t> torch_shape;  // written reversed as ggml dims
  uint32_t type = 0;
  std::string data;  // encoded bytes (size checked against type and shape)
};
struct GgufWriteValue {
  std::string key;
  GgufValue value;
};
// Serialises a version-3 GGUF file with `alignment` (32 unless general.alignment is among `kv`) and writes it
// atomically (temp + rename).
void write_gguf(const std::string& path, const std::vector<GgufWriteValue>& kv, const std::vector<GgufWriteTensor>& tensors);

}  // namespace russ::model
