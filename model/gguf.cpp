// GGUF reader, ggml dequantisation and the GGUF writer (gguf.h). Every read goes through Cursor, which checks the
// bytes it needs against what is left of the file first; counts are checked against the smallest size their items
// could take before anything is reserved, so no header can make us allocate more than the file could describe.
#include "model/gguf.h"

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>

#include "common/error.h"
#include "common/files.h"

namespace russ::model {
namespace {

constexpr uint64_t kMaxStringBytes = 1ull << 30;  // no key, name or value string is larger than 1 GiB
constexpr int kMaxArrayDepth = 8;                 // nested arrays deeper than this are refused
constexpr uint32_t kMaxDims = 4;                  // GGML_MAX_DIMS

class Cursor {
 public:
  Cursor(const char* data, uint64_t size, const std::string& where) : p_(data), size_(size), where_(where) {}

  uint64_t offset() const { return off_; }
  uint64_t left() const { return size_ - off_; }

  void need(uint64_t n, const std::string& what) const {
    if (n > left())
      fail(Location{where_}, "truncated at byte " + std::to_string(off_) + ": " + what + " needs " + std::to_string(n) +
                                 " bytes, " + std::to_string(left()) + " left",
           "the file is cut short or a size in its header is wrong");
  }
  template <typename T>
  T read(const std::string& what) {
    need(sizeof(T), what);
    T v;
    std::memcpy(&v, p_ + off_, sizeof(T));
    off_ += sizeof(T);
    return v;
  }
  std::string read_string(const std::string& what) {
    const uint64_t n = read<uint64_t>(what + " (length)");
    if (n > kMaxStringBytes)
      fail(Location{where_}, what + " at byte " + std::to_string(off_ - 8) + " claims " + std::to_string(n) + " bytes",
           "strings longer than 1 GiB are refused");
    need(n, what);
    std::string s(p_ + off_, n);
    off_ += n;
    return s;
  }
  void skip_to(uint64_t off, const std::string& what) {
    if (off > size_) fail(Location{where_}, what + ": offset " + std::to_string(off) + " is past the end of the file");
    off_ = off;
  }

 private:
  const char* p_;
  uint64_t size_;
  uint64_t off_ = 0;
  std::string where_;
};

uint64_t scalar_size(GgufType t) {
  switch (t) {
    case GgufType::Uint8: case GgufType::Int8: case GgufType::Bool: return 1;
    case GgufType::Uint16: case GgufType::Int16: return 2;
    case GgufType::Uint32: case GgufType::Int32: case GgufType::Float32: return 4;
    case GgufType::Uint64: case GgufType::Int64: case GgufType::Float64: return 8;
    case GgufType::String: return 8;  // at least its length
    case GgufType::Array: return 12;  // at least its element type and count
  }
  return 0;
}

bool is_integer(GgufType t) {
  switch (t) {
    case GgufType::Uint8: case GgufType::Int8: case GgufType::Uint16: case GgufType::Int16: case GgufType::Uint32:
    case GgufType::Int32: case GgufType::Uint64: case GgufType::Int64: case GgufType::Bool: return true;
    default: return false;
  }
}
bool is_float(GgufType t) { return t == GgufType::Float32 || t == GgufType::Float64; }

GgufType checked_type(uint32_t raw, Cursor& c, const std::string& where, const std::string& what) {
  if (raw > static_cast<uint32_t>(GgufType::Float64))
    fail(Location{where}, what + ": unknown metadata value type " + std::to_string(raw) + " at byte " +
                              std::to_string(c.offset() - 4),
         "GGUF defines types 0-12");
  return static_cast<GgufType>(raw);
}

// Reads one scalar of type t into v (integers into v.i, floats into v.f, strings into v.s).
void read_scalar(Cursor& c, GgufType t, GgufValue& v, const std::string& where, const std::string& what) {
  switch (t) {
    case GgufType::Uint8: v.i = c.read<uint8_t>(what); break;
    case GgufType::Int8: v.i = c.read<int8_t>(what); break;
    case GgufType::Uint16: v.i = c.read<uint16_t>(what); break;
    case GgufType::Int16: v.i = c.read<int16_t>(what); break;
    case GgufType::Uint32: v.i = c.read<uint32_t>(what); break;
    case GgufType::Int32: v.i = c.read<int32_t>(what); break;
    case GgufType::Int64: v.i = c.read<int64_t>(what); break;
    case GgufType::Uint64: {
      const uint64_t u = c.read<uint64_t>(what);
      if (u > static_cast<uint64_t>(std::numeric_limits<int64_t>::max()))
        fail(Location{where}, what + ": uint64 value " + std::to_string(u) + " is above 2^63-1", "russ refuses it");
      v.i = static_cast<int64_t>(u);
      break;
    }
    case GgufType::Bool: {
      const uint8_t b = c.read<uint8_t>(what);
      if (b > 1) fail(Location{where}, what + ": bool byte is " + std::to_string(b), "GGUF bools are 0 or 1");
      v.i = b;
      break;
    }
    case GgufType::Float32: v.f = c.read<float>(what); break;
    case GgufType::Float64: v.f = c.read<double>(what); break;
    case GgufType::String: v.s = c.read_string(what); break;
    case GgufType::Array: break;  // handled by read_value
  }
}

GgufValue read_value(Cursor& c, GgufType t, const std::string& where, const std::string& what, int depth) {
  GgufValue v;
  v.type = t;
  if (t != GgufType::Array) {
    read_scalar(c, t, v, where, what);
    return v;
  }
  if (depth >= kMaxArrayDepth)
    fail(Location{where}, what + ": arrays nested deeper than " + std::to_string(kMaxArrayDepth), "russ refuses them");
  v.elem_type = checked_type(c.read<uint32_t>(what + " (array type)"), c, where, what);
  v.count = c.read<uint64_t>(what + " (array length)");
  const uint64_t min_elem = scalar_size(v.elem_type);
  if (v.count > c.left() / min_elem)
    fail(Location{where}, what + ": array of " + std::to_string(v.count) + " " + gguf_type_name(v.elem_type) +
                              " values cannot fit in the " + std::to_string(c.left()) + " bytes left",
         "the count in the header is wrong");
  if (v.elem_type == GgufType::Array) {
    v.items.reserve(v.count);
    for (uint64_t k = 0; k < v.count; ++k)
      v.items.push_back(read_value(c, GgufType::Array, where, what + "[" + std::to_string(k) + "]", depth + 1));
  } else if (v.elem_type == GgufType::String) {
    v.strings.reserve(v.count);
    for (uint64_t k = 0; k < v.count; ++k) v.strings.push_back(c.read_string(what + "[" + std::to_string(k) + "]"));
  } else if (is_float(v.elem_type)) {
    v.floats.reserve(v.count);
    GgufValue e;
    for (uint64_t k = 0; k < v.count; ++k) {
      read_scalar(c, v.elem_type, e, where, what);
      v.floats.push_back(e.f);
    }
  } else {
    v.ints.reserve(v.count);
    GgufValue e;
    for (uint64_t k = 0; k < v.count; ++k) {
      read_scalar(c, v.elem_type, e, where, what);
      v.ints.push_back(e.i);
    }
  }
  return v;
}

bool mul_overflows(uint64_t a, uint64_t b, uint64_t* out) { return __builtin_mul_overflow(a, b, out); }

}  // namespace

std::string gguf_type_name(GgufType t) {
  static const char* names[] = {"uint8", "int8", "uint16", "int16", "uint32", "int32", "float32",
                                "bool",  "string", "array", "uint64", "int64", "float64"};
  const auto i = static_cast<uint32_t>(t);
  return i < 13 ? names[i] : "type " + std::to_string(i);
}

std::string ggml_type_name(uint32_t t) {
  switch (static_cast<GgmlType>(t)) {
    case GgmlType::F32: return "F32";
    case GgmlType::F16: return "F16";
    case GgmlType::Q4_0: return "Q4_0";
    case GgmlType::Q4_1: return "Q4_1";
    case GgmlType::Q5_0: return "Q5_0";
    case GgmlType::Q5_1: return "Q5_1";
    case GgmlType::Q8_0: return "Q8_0";
    case GgmlType::Q8_1: return "Q8_1";
    case GgmlType::Q2_K: return "Q2_K";
    case GgmlType::Q3_K: return "Q3_K";
    case GgmlType::Q4_K: return "Q4_K";
    case GgmlType::Q5_K: return "Q5_K";
    case GgmlType::Q6_K: return "Q6_K";
    case GgmlType::Q8_K: return "Q8_K";
    case GgmlType::BF16: return "BF16";
  }
  return "ggml type " + std::to_string(t);
}

bool ggml_type_block(uint32_t t, int64_t* block_elems, int64_t* block_bytes) {
  int64_t e = 0, b = 0;
  switch (static_cast<GgmlType>(t)) {
    case GgmlType::F32: e = 1; b = 4; break;
    case GgmlType::F16: e = 1; b = 2; break;
    case GgmlType::BF16: e = 1; b = 2; break;
    case GgmlType::Q4_0: e = 32; b = 2 + 16; break;
    case GgmlType::Q4_1: e = 32; b = 4 + 16; break;
    case GgmlType::Q5_0: e = 32; b = 2 + 4 + 16; break;
    case GgmlType::Q5_1: e = 32; b = 4 + 4 + 16; break;
    case GgmlType::Q8_0: e = 32; b = 2 + 32; break;
    case GgmlType::Q4_K: e = 256; b = 4 + 12 + 128; break;
    case GgmlType::Q5_K: e = 256; b = 4 + 12 + 32 + 128; break;
    case GgmlType::Q6_K: e = 256; b = 128 + 64 + 16 + 2; break;
    default: return false;
  }
  *block_elems = e;
  *block_bytes = b;
  return true;
}

int64_t GgufTensorInfo::elements() const {
  int64_t n = 1;
  for (auto d : dims) n *= d;
  return n;
}

std::vector<int64_t> GgufTensorInfo::torch_shape() const { return {dims.rbegin(), dims.rend()}; }

// ---- half precision, integer only (no FMA or rounding-mode dependence) ----

float half_to_float(uint16_t h) {
  const uint32_t sign = static_cast<uint32_t>(h & 0x8000) << 16;
  uint32_t exp = (h >> 10) & 0x1F;
  uint32_t mant = h & 0x3FF;
  uint32_t bits;
  if (exp == 0x1F) {
    bits = sign | 0x7F800000u | (mant << 13);  // inf / NaN (payload kept)
  } else if (exp != 0) {
    bits = sign | ((exp + 112) << 23) | (mant << 13);
  } else if (mant == 0) {
    bits = sign;
  } else {  // subnormal: normalise
    int e = -1;
    do {
      ++e;
      mant <<= 1;
    } while ((mant & 0x400) == 0);
    bits = sign | (static_cast<uint32_t>(112 - e) << 23) | ((mant & 0x3FF) << 13);
  }
  float f;
  std::memcpy(&f, &bits, 4);
  return f;
}

uint16_t float_to_half(float f) {
  uint32_t x;
  std::memcpy(&x, &f, 4);
  const uint16_t sign = static_cast<uint16_t>((x >> 16) & 0x8000);
  const uint32_t ax = x & 0x7FFFFFFFu;
  if (ax > 0x7F800000u) return sign | 0x7E00;   // NaN: the quiet NaN ggml's conversion gives
  if (ax == 0x7F800000u) return sign | 0x7C00;  // inf; finite overflow becomes inf through the carry below
  const int32_t exp = static_cast<int32_t>(ax >> 23) - 127;
  if (exp < -25) return sign;  // below half the smallest subnormal: rounds to zero
  uint32_t mant = (ax & 0x7FFFFFu) | 0x800000u;  // with the implicit bit
  int32_t shift;
  uint32_t base_exp;
  if (exp < -14) {  // subnormal half
    shift = 13 + (-14 - exp);
    base_exp = 0;
  } else {
    shift = 13;
    base_exp = static_cast<uint32_t>(exp + 15);
    mant &= 0x7FFFFFu;
  }
  uint32_t q = mant >> shift;
  const uint32_t rem = mant & ((1u << shift) - 1);
  const uint32_t half = 1u << (shift - 1);
  if (rem > half || (rem == half && (q & 1))) ++q;
  uint32_t h = (base_exp << 10) + q;  // a carry out of the mantissa bumps the exponent, correctly
  if (h >= 0x7C00) h = 0x7C00;
  return static_cast<uint16_t>(sign | h);
}

// ---- dequantisation (ggml-quants.c reference kernels; the operation order matches gguf-py's numpy code) ----

namespace {

inline float f16_at(const uint8_t* p) {
  uint16_t h;
  std::memcpy(&h, p, 2);
  return half_to_float(h);
}

void get_scale_min_k4(int j, const uint8_t* q, uint8_t* d, uint8_t* m) {
  if (j < 4) {
    *d = q[j] & 63;
    *m = q[j + 4] & 63;
  } else {
    *d = (q[j + 4] & 0xF) | ((q[j - 4] >> 6) << 4);
    *m = (q[j + 4] >> 4) | ((q[j] >> 6) << 4);
  }
}

void deq_q4_0(const uint8_t* b, float* y) {
  const float d = f16_at(b);
  const uint8_t* qs = b + 2;
  for (int j = 0; j < 16; ++j) {
    y[j] = d * static_cast<float>((qs[j] & 0x0F) - 8);
    y[j + 16] = d * static_cast<float>((qs[j] >> 4) - 8);
  }
}
void deq_q4_1(const uint8_t* b, float* y) {
  const float d = f16_at(b), m = f16_at(b + 2);
  const uint8_t* qs = b + 4;
  for (int j = 0; j < 16; ++j) {
    const float a = d * static_cast<float>(qs[j] & 0x0F);
    const float c = d * static_cast<float>(qs[j] >> 4);
    y[j] = a + m;
    y[j + 16] = c + m;
  }
}
void deq_q5_0(const uint8_t* b, float* y) {
  const float d = f16_at(b);
  uint32_t qh;
  std::memcpy(&qh, b + 2, 4);
  const uint8_t* qs = b + 6;
  for (int j = 0; j < 16; ++j) {
    const uint8_t h0 = ((qh >> j) << 4) & 0x10;
    const uint8_t h1 = (qh >> (j + 12)) & 0x10;
    y[j] = d * static_cast<float>(((qs[j] & 0x0F) | h0) - 16);
    y[j + 16] = d * static_cast<float>(((qs[j] >> 4) | h1) - 16);
  }
}
void deq_q5_1(const uint8_t* b, float* y) {
  const float d = f16_at(b), m = f16_at(b + 2);
  uint32_t qh;
  std::memcpy(&qh, b + 4, 4);
  const uint8_t* qs = b + 8;
  for (int j = 0; j < 16; ++j) {
    const uint8_t h0 = ((qh >> j) << 4) & 0x10;
    const uint8_t h1 = (qh >> (j + 12)) & 0x10;
    const float a = d * static_cast<float>((qs[j] & 0x0F) | h0);
    const float c = d * static_cast<float>((qs[j] >> 4) | h1);
    y[j] = a + m;
    y[j + 16] = c + m;
  }
}
void deq_q8_0(const uint8_t* b, float* y) {
  const float d = f16_at(b);
  const auto* qs = reinterpret_cast<const int8_t*>(b + 2);
  for (int j = 0; j < 32; ++j) y[j] = d * static_cast<float>(qs[j]);
}
void deq_q4_k(const uint8_t* b, float* y) {
  const float d = f16_at(b), dmin = f16_at(b + 2);
  const uint8_t* scales = b + 4;
  const uint8_t* q = b + 16;
  int is = 0;
  for (int j = 0; j < 256; j += 64) {
    uint8_t sc, m;
    get_scale_min_k4(is, scales, &sc, &m);
    const float d1 = d * sc, m1 = dmin * m;
    get_scale_min_k4(is + 1, scales, &sc, &m);
    const float d2 = d * sc, m2 = dmin * m;
    for (int l = 0; l < 32; ++l) {
      const float a = d1 * static_cast<float>(q[l] & 0xF);
      *y++ = a - m1;
    }
    for (int l = 0; l < 32; ++l) {
      const float a = d2 * static_cast<float>(q[l] >> 4);
      *y++ = a - m2;
    }
    q += 32;
    is += 2;
  }
}
void deq_q5_k(const uint8_t* b, float* y) {
  const float d = f16_at(b), dmin = f16_at(b + 2);
  const uint8_t* scales = b + 4;
  const uint8_t* qh = b + 16;
  const uint8_t* ql = b + 48;
  int is = 0;
  uint8_t u1 = 1, u2 = 2;
  for (int j = 0; j < 256; j += 64) {
    uint8_t sc, m;
    get_scale_min_k4(is, scales, &sc, &m);
    const float d1 = d * sc, m1 = dmin * m;
    get_scale_min_k4(is + 1, scales, &sc, &m);
    const float d2 = d * sc, m2 = dmin * m;
    for (int l = 0; l < 32; ++l) {
      const float a = d1 * static_cast<float>((ql[l] & 0xF) + ((qh[l] & u1) ? 16 : 0));
      *y++ = a - m1;
    }
    for (int l = 0; l < 32; ++l) {
      const float a = d2 * static_cast<float>((ql[l] >> 4) + ((qh[l] & u2) ? 16 : 0));
      *y++ = a - m2;
    }
    ql += 32;
    is += 2;
    u1 = static_cast<uint8_t>(u1 << 2);
    u2 = static_cast<uint8_t>(u2 << 2);
  }
}
void deq_q6_k(const uint8_t* b, float* y) {
  const uint8_t* ql = b;
  const uint8_t* qh = b + 128;
  const auto* sc = reinterpret_cast<const int8_t*>(b + 192);
  const float d = f16_at(b + 208);
  for (int n = 0; n < 256; n += 128) {
    for (int l = 0; l < 32; ++l) {
      const int is = l / 16;
      const int q1 = static_cast<int8_t>((ql[l] & 0xF) | (((qh[l] >> 0) & 3) << 4)) - 32;
      const int q2 = static_cast<int8_t>((ql[l + 32] & 0xF) | (((qh[l] >> 2) & 3) << 4)) - 32;
      const int q3 = static_cast<int8_t>((ql[l] >> 4) | (((qh[l] >> 4) & 3) << 4)) - 32;
      const int q4 = static_cast<int8_t>((ql[l + 32] >> 4) | (((qh[l] >> 6) & 3) << 4)) - 32;
      y[l] = (d * static_cast<float>(sc[is])) * static_cast<float>(q1);
      y[l + 32] = (d * static_cast<float>(sc[is + 2])) * static_cast<float>(q2);
      y[l + 64] = (d * static_cast<float>(sc[is + 4])) * static_cast<float>(q3);
      y[l + 96] = (d * static_cast<float>(sc[is + 6])) * static_cast<float>(q4);
    }
    y += 128;
    ql += 64;
    qh += 32;
    sc += 8;
  }
}

}  // namespace

void ggml_dequantize(uint32_t type, const char* src, int64_t n, float* dst, const std::string& where) {
  int64_t be = 0, bb = 0;
  if (!ggml_type_block(type, &be, &bb))
    fail(Location{where}, "tensor type " + ggml_type_name(type) + " is not supported",
         "russ reads F32, F16, BF16, Q4_0, Q4_1, Q5_0, Q5_1, Q8_0, Q4_K, Q5_K and Q6_K; requantise the file with llama.cpp");
  if (n % be != 0)
    fail(Location{where}, std::to_string(n) + " elements are not a whole number of " + ggml_type_name(type) + " blocks");
  const auto* s = reinterpret_cast<const uint8_t*>(src);
  const int64_t blocks = n / be;
  switch (static_cast<GgmlType>(type)) {
    case GgmlType::F32: std::memcpy(dst, src, static_cast<size_t>(n) * 4); return;
    case GgmlType::F16:
      for (int64_t i = 0; i < n; ++i) dst[i] = f16_at(s + 2 * i);
      return;
    case GgmlType::BF16:
      for (int64_t i = 0; i < n; ++i) {
        uint16_t h;
        std::memcpy(&h, s + 2 * i, 2);
        const uint32_t bits = static_cast<uint32_t>(h) << 16;
        std::memcpy(dst + i, &bits, 4);
      }
      return;
    default: break;
  }
  void (*kernel)(const uint8_t*, float*) = nullptr;
  switch (static_cast<GgmlType>(type)) {
    case GgmlType::Q4_0: kernel = deq_q4_0; break;
    case GgmlType::Q4_1: kernel = deq_q4_1; break;
    case GgmlType::Q5_0: kernel = deq_q5_0; break;
    case GgmlType::Q5_1: kernel = deq_q5_1; break;
    case GgmlType::Q8_0: kernel = deq_q8_0; break;
    case GgmlType::Q4_K: kernel = deq_q4_k; break;
    case GgmlType::Q5_K: kernel = deq_q5_k; break;
    case GgmlType::Q6_K: kernel = deq_q6_k; break;
    default: fail(Location{where}, "tensor type " + ggml_type_name(type) + " is not supported");
  }
  for (int64_t k = 0; k < blocks; ++k) kernel(s + k * bb, dst + k * be);
}

std::string ggml_quantize_q8_0(const float* src, int64_t n) {
  if (n % 32 != 0) fail("Q8_0 quantisation needs a multiple of 32 elements, got " + std::to_string(n));
  std::string out(static_cast<size_t>(n / 32) * 34, '\0');
  for (int64_t b = 0; b < n / 32; ++b) {
    const float* x = src + b * 32;
    float amax = 0.0f;
    for (int j = 0; j < 32; ++j) amax = std::max(amax, std::fabs(x[j]));
    const float d = amax / 127.0f;
    const float id = d != 0.0f ? 1.0f / d : 0.0f;
    const uint16_t dh = float_to_half(d);
    char* o = out.data() + b * 34;
    std::memcpy(o, &dh, 2);
    for (int j = 0; j < 32; ++j) o[2 + j] = static_cast<char>(static_cast<int8_t>(std::roundf(x[j] * id)));
  }
  return out;
}

// ---- the reader ----

bool is_gguf_path(const std::string& path) {
  if (path.size() >= 5 && path.compare(path.size() - 5, 5, ".gguf") == 0) return true;
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0 || !S_ISREG(st.st_mode)) return false;
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NONBLOCK);
  if (fd < 0) return false;
  char magic[4] = {};
  const bool yes = ::read(fd, magic, 4) == 4 && std::memcmp(magic, "GGUF", 4) == 0;
  ::close(fd);
  return yes;
}

GgufFile GgufFile::open(const std::string& path) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NONBLOCK);
  if (fd < 0) fail(Location{path}, std::string("cannot open: ") + std::strerror(errno));
  struct stat st {};
  if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
    ::close(fd);
    fail(Location{path}, "not a regular file", "pass a .gguf file");
  }
  const auto size = static_cast<uint64_t>(st.st_size);
  if (size < 24) {
    ::close(fd);
    fail(Location{path}, "too short for a GGUF header (" + std::to_string(size) + " bytes)");
  }
  void* map = ::mmap(nullptr, size, PROT_READ, MAP_PRIVATE, fd, 0);
  ::close(fd);
  if (map == MAP_FAILED) fail(Location{path}, std::string("cannot map: ") + std::strerror(errno));
  GgufFile f = parse(static_cast<const char*>(map), size, path);
  f.mapping_ = std::shared_ptr<void>(map, [size](void* p) { ::munmap(p, size); });
  return f;
}

GgufFile GgufFile::parse(const char* data, uint64_t size, const std::string& where) {
  GgufFile f;
  f.data_ = data;
  f.size_ = size;
  f.where_ = where;
  Cursor c(data, size, where);
  c.need(4, "magic");
  if (std::memcmp(data, "GGUF", 4) != 0) fail(Location{where}, "not a GGUF file (no 'GGUF' magic)", "pass a .gguf file");
  c.skip_to(4, "magic");
  f.version_ = c.read<uint32_t>("version");
  if (f.version_ != 2 && f.version_ != 3) {
    const uint32_t swapped = __builtin_bswap32(f.version_);
    fail(Location{where}, "GGUF version " + std::to_string(f.version_) + " is not supported",
         swapped == 2 || swapped == 3 ? "this is a big-endian GGUF; russ reads little-endian files"
                                      : "russ reads versions 2 and 3 (version 1 used 32-bit counts; convert it with llama.cpp)");
  }
  const uint64_t n_tensors = c.read<uint64_t>("tensor count");
  const uint64_t n_kv = c.read<uint64_t>("metadata count");
  // Smallest encodings: a metadata entry is 8 (key length) + 4 (type) + 1 bytes, a tensor info 8 + 4 + 4 + 8.
  if (n_kv > c.left() / 13)
    fail(Location{where}, "header claims " + std::to_string(n_kv) + " metadata entries; the file cannot hold them");
  if (n_tensors > c.left() / 24)
    fail(Location{where}, "header claims " + std::to_string(n_tensors) + " tensors; the file cannot hold them");
  for (uint64_t k = 0; k < n_kv; ++k) {
    const std::string key = c.read_string("metadata key #" + std::to_string(k));
    const std::string what = "metadata '" + key + "'";
    const GgufType t = checked_type(c.read<uint32_t>(what + " (type)"), c, where, what);
    GgufValue v = read_value(c, t, where, what, 0);
    if (f.metadata_.count(key)) fail(Location{where}, "metadata key '" + key + "' appears twice");
    f.key_order_.push_back(key);
    f.metadata_.emplace(key, std::move(v));
  }
  if (f.has("general.alignment")) {
    const GgufValue& a = f.metadata_.at("general.alignment");
    if (!is_integer(a.type) || a.i <= 0 || (a.i & (a.i - 1)) != 0 || a.i > (1 << 20))
      fail(Location{where}, "general.alignment must be a power of two up to 1 MiB");
    f.alignment_ = static_cast<uint64_t>(a.i);
  }
  f.tensors_.reserve(n_tensors);
  std::map<std::string, size_t>& seen = f.index_;
  for (uint64_t k = 0; k < n_tensors; ++k) {
    GgufTensorInfo t;
    t.name = c.read_string("tensor name #" + std::to_string(k));
    const std::string what = "tensor '" + t.name + "'";
    const uint32_t n_dims = c.read<uint32_t>(what + " (dimension count)");
    if (n_dims == 0 || n_dims > kMaxDims)
      fail(Location{where}, what + " has " + std::to_string(n_dims) + " dimensions", "ggml tensors have 1 to 4");
    uint64_t elems = 1;
    for (uint32_t d = 0; d < n_dims; ++d) {
      const int64_t dim = c.read<int64_t>(what + " (dimension)");
      if (dim <= 0) fail(Location{where}, what + " has dimension " + std::to_string(dim), "dimensions must be positive");
      if (mul_overflows(elems, static_cast<uint64_t>(dim), &elems) || elems > (1ull << 62))
        fail(Location{where}, what + ": element count overflows");
      t.dims.push_back(dim);
    }
    t.type = c.read<uint32_t>(what + " (type)");
    t.offset = c.read<uint64_t>(what + " (offset)");
    int64_t be = 0, bb = 0;
    if (!ggml_type_block(t.type, &be, &bb))
      fail(Location{where}, what + " has type " + ggml_type_name(t.type) + ", which russ cannot read",
           "russ reads F32, F16, BF16, Q4_0, Q4_1, Q5_0, Q5_1, Q8_0, Q4_K, Q5_K and Q6_K");
    if (t.dims[0] % be != 0)
      fail(Location{where}, what + ": row length " + std::to_string(t.dims[0]) + " is not a multiple of the " +
                                ggml_type_name(t.type) + " block (" + std::to_string(be) + ")");
    if (mul_overflows(elems / static_cast<uint64_t>(be), static_cast<uint64_t>(bb), &t.bytes))
      fail(Location{where}, what + ": byte size overflows");
    if (t.offset % f.alignment_ != 0)
      fail(Location{where}, what + ": offset " + std::to_string(t.offset) + " is not aligned to " +
                                std::to_string(f.alignment_));
    if (seen.count(t.name)) fail(Location{where}, "tensor '" + t.name + "' appears twice");
    seen[t.name] = f.tensors_.size();
    f.tensors_.push_back(std::move(t));
  }
  const uint64_t pos = c.offset();
  f.data_offset_ = (pos + f.alignment_ - 1) / f.alignment_ * f.alignment_;
  if (f.data_offset_ > size && !f.tensors_.empty())
    fail(Location{where}, "truncated: the data section would start at byte " + std::to_string(f.data_offset_) +
                              " of a " + std::to_string(size) + "-byte file");
  const uint64_t data_size = size >= f.data_offset_ ? size - f.data_offset_ : 0;
  // Tensors must lie inside the data section and must not overlap.
  std::vector<std::pair<uint64_t, const GgufTensorInfo*>> spans;
  for (const auto& t : f.tensors_) {
    if (t.offset > data_size || t.bytes > data_size - t.offset)
      fail(Location{where}, "tensor '" + t.name + "' (" + std::to_string(t.bytes) + " bytes at data offset " +
                                std::to_string(t.offset) + ") runs past the end of the file (" +
                                std::to_string(data_size) + " data bytes)",
           "the file is truncated or its tensor table is wrong");
    spans.emplace_back(t.offset, &t);
  }
  std::sort(spans.begin(), spans.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  for (size_t k = 1; k < spans.size(); ++k) {
    const auto* prev = spans[k - 1].second;
    if (prev->offset + prev->bytes > spans[k].first)
      fail(Location{where}, "tensors '" + prev->name + "' and '" + spans[k].second->name + "' overlap");
  }
  return f;
}

const GgufValue& GgufFile::at(const std::string& key) const {
  auto it = metadata_.find(key);
  if (it == metadata_.end()) fail(Location{where_}, "GGUF metadata has no '" + key + "'");
  return it->second;
}

std::string GgufFile::get_string(const std::string& key) const {
  const GgufValue& v = at(key);
  if (v.type != GgufType::String)
    fail(Location{where_}, "metadata '" + key + "' is " + gguf_type_name(v.type) + ", expected a string");
  return v.s;
}
int64_t GgufFile::get_int(const std::string& key) const {
  const GgufValue& v = at(key);
  if (!is_integer(v.type) || v.type == GgufType::Bool)
    fail(Location{where_}, "metadata '" + key + "' is " + gguf_type_name(v.type) + ", expected an integer");
  return v.i;
}
double GgufFile::get_float(const std::string& key) const {
  const GgufValue& v = at(key);
  if (is_float(v.type)) return v.f;
  if (is_integer(v.type) && v.type != GgufType::Bool) return static_cast<double>(v.i);
  fail(Location{where_}, "metadata '" + key + "' is " + gguf_type_name(v.type) + ", expected a number");
}
bool GgufFile::get_bool(const std::string& key) const {
  const GgufValue& v = at(key);
  if (v.type != GgufType::Bool)
    fail(Location{where_}, "metadata '" + key + "' is " + gguf_type_name(v.type) + ", expected a bool");
  return v.i != 0;
}
std::string GgufFile::get_string_or(const std::string& key, const std::string& fallback) const {
  return has(key) ? get_string(key) : fallback;
}
int64_t GgufFile::get_int_or(const std::string& key, int64_t fallback) const { return has(key) ? get_int(key) : fallback; }
double GgufFile::get_float_or(const std::string& key, double fallback) const {
  return has(key) ? get_float(key) : fallback;
}
bool GgufFile::get_bool_or(const std::string& key, bool fallback) const { return has(key) ? get_bool(key) : fallback; }

const std::vector<std::string>& GgufFile::get_strings(const std::string& key) const {
  const GgufValue& v = at(key);
  if (v.type != GgufType::Array || v.elem_type != GgufType::String)
    fail(Location{where_}, "metadata '" + key + "' is not an array of strings");
  return v.strings;
}
const std::vector<int64_t>& GgufFile::get_ints(const std::string& key) const {
  const GgufValue& v = at(key);
  if (v.type != GgufType::Array || !is_integer(v.elem_type))
    fail(Location{where_}, "metadata '" + key + "' is not an array of integers");
  return v.ints;
}

const GgufTensorInfo* GgufFile::find_tensor(const std::string& name) const {
  auto it = index_.find(name);
  return it == index_.end() ? nullptr : &tensors_[it->second];
}

const char* GgufFile::tensor_data(const GgufTensorInfo& t) const { return data_ + data_offset_ + t.offset; }

std::vector<float> GgufFile::dequantize(const GgufTensorInfo& t) const {
  std::vector<float> out(static_cast<size_t>(t.elements()));
  ggml_dequantize(t.type, tensor_data(t), t.elements(), out.data(), where_ + ": tensor '" + t.name + "'");
  return out;
}

// ---- the writer ----

GgufValue GgufValue::string(const std::string& s) {
  GgufValue v;
  v.type = GgufType::String;
  v.s = s;
  return v;
}
GgufValue GgufValue::u32(int64_t i) {
  GgufValue v;
  v.type = GgufType::Uint32;
  v.i = i;
  return v;
}
GgufValue GgufValue::f32(double f) {
  GgufValue v;
  v.type = GgufType::Float32;
  v.f = f;
  return v;
}
GgufValue GgufValue::strings_array(std::vector<std::string> items) {
  GgufValue v;
  v.type = GgufType::Array;
  v.elem_type = GgufType::String;
  v.count = items.size();
  v.strings = std::move(items);
  return v;
}

namespace {

void put_bytes(std::string& o, const void* p, size_t n) { o.append(static_cast<const char*>(p), n); }
template <typename T>
void put(std::string& o, T v) {
  put_bytes(o, &v, sizeof(T));
}
void put_string(std::string& o, const std::string& s) {
  put<uint64_t>(o, s.size());
  o += s;
}

void put_scalar(std::string& o, GgufType t, int64_t i, double f, const std::string& s) {
  switch (t) {
    case GgufType::Uint8: put<uint8_t>(o, static_cast<uint8_t>(i)); break;
    case GgufType::Int8: put<int8_t>(o, static_cast<int8_t>(i)); break;
    case GgufType::Uint16: put<uint16_t>(o, static_cast<uint16_t>(i)); break;
    case GgufType::Int16: put<int16_t>(o, static_cast<int16_t>(i)); break;
    case GgufType::Uint32: put<uint32_t>(o, static_cast<uint32_t>(i)); break;
    case GgufType::Int32: put<int32_t>(o, static_cast<int32_t>(i)); break;
    case GgufType::Uint64: put<uint64_t>(o, static_cast<uint64_t>(i)); break;
    case GgufType::Int64: put<int64_t>(o, i); break;
    case GgufType::Bool: put<uint8_t>(o, i ? 1 : 0); break;
    case GgufType::Float32: put<float>(o, static_cast<float>(f)); break;
    case GgufType::Float64: put<double>(o, f); break;
    case GgufType::String: put_string(o, s); break;
    case GgufType::Array: break;
  }
}

void put_value(std::string& o, const GgufValue& v) {
  if (v.type != GgufType::Array) {
    put_scalar(o, v.type, v.i, v.f, v.s);
    return;
  }
  put<uint32_t>(o, static_cast<uint32_t>(v.elem_type));
  if (v.elem_type == GgufType::Array) {
    put<uint64_t>(o, v.items.size());
    for (const auto& it : v.items) put_value(o, it);
  } else if (v.elem_type == GgufType::String) {
    put<uint64_t>(o, v.strings.size());
    for (const auto& s : v.strings) put_string(o, s);
  } else if (is_float(v.elem_type)) {
    put<uint64_t>(o, v.floats.size());
    for (double x : v.floats) put_scalar(o, v.elem_type, 0, x, "");
  } else {
    put<uint64_t>(o, v.ints.size());
    for (int64_t x : v.ints) put_scalar(o, v.elem_type, x, 0, "");
  }
}

}  // namespace

void write_gguf(const std::string& path, const std::vector<GgufWriteValue>& kv, const std::vector<GgufWriteTensor>& tensors) {
  uint64_t alignment = 32;
  for (const auto& e : kv)
    if (e.key == "general.alignment") alignment = static_cast<uint64_t>(e.value.i);
  std::string o;
  o += "GGUF";
  put<uint32_t>(o, 3);
  put<uint64_t>(o, tensors.size());
  put<uint64_t>(o, kv.size());
  for (const auto& e : kv) {
    put_string(o, e.key);
    put<uint32_t>(o, static_cast<uint32_t>(e.value.type));
    put_value(o, e.value);
  }
  uint64_t offset = 0;
  std::vector<uint64_t> offsets;
  for (const auto& t : tensors) {
    int64_t be = 0, bb = 0;
    if (!ggml_type_block(t.type, &be, &bb)) fail(Location{path}, "cannot write tensor type " + ggml_type_name(t.type));
    int64_t n = 1;
    for (auto d : t.torch_shape) n *= d;
    if (t.torch_shape.empty() || t.torch_shape.back() % be != 0 ||
        static_cast<uint64_t>(n / be * bb) != t.data.size())
      fail(Location{path}, "tensor '" + t.name + "': " + std::to_string(t.data.size()) + " bytes do not match its " +
                               ggml_type_name(t.type) + " shape");
    put_string(o, t.name);
    put<uint32_t>(o, static_cast<uint32_t>(t.torch_shape.size()));
    for (auto it = t.torch_shape.rbegin(); it != t.torch_shape.rend(); ++it) put<uint64_t>(o, static_cast<uint64_t>(*it));
    put<uint32_t>(o, t.type);
    put<uint64_t>(o, offset);
    offsets.push_back(offset);
    offset += (t.data.size() + alignment - 1) / alignment * alignment;
  }
  o.resize((o.size() + alignment - 1) / alignment * alignment, '\0');
  for (const auto& t : tensors) {
    o += t.data;
    o.resize((o.size() + alignment - 1) / alignment * alignment, '\0');
  }
  write_file_atomic(path, o);
}

}  // namespace russ::model
