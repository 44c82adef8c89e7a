// safetensors: round trips of F32/BF16/F16 tensors, and every malformed header or size a clean russ::Error.
#include <gtest/gtest.h>

#include "common/error.h"
#include "common/files.h"
#include "model/checkpoint.h"
#include "model/safetensors.h"
#include "tests/model/test_util.h"

using namespace russ::model;

namespace {

std::string file_with_header(const std::string& header, size_t data_bytes) {
  std::string out(8, '\0');
  const uint64_t n = header.size();
  for (int i = 0; i < 8; ++i) out[i] = static_cast<char>((n >> (8 * i)) & 0xff);
  return out + header + std::string(data_bytes, '\x01');
}

void expect_invalid(const std::string& bytes, const std::string& needle) {
  try {
    parse_safetensors_header(bytes.data(), bytes.size(), "t.safetensors");
    FAIL() << "accepted a malformed file (" << needle << ")";
  } catch (const russ::Error& e) {
    EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("t.safetensors"), std::string::npos) << e.what();
  }
}

}  // namespace

TEST(Safetensors, RoundTripsFloatDtypesExactly) {
  const std::string dir = russ::model::testing::temp_dir("st");
  torch::manual_seed(3);
  const NamedTensors in = {{"a.f32", torch::randn({3, 5})},
                           {"b.bf16", torch::randn({7}).to(torch::kBFloat16)},
                           {"c.f16", torch::randn({2, 2, 2}).to(torch::kFloat16)},
                           {"d.empty", torch::zeros({0, 4})},
                           {"e.i64", torch::arange(6)}};
  save_safetensors(dir + "/x.safetensors", in);
  const auto out = load_safetensors(dir + "/x.safetensors");
  ASSERT_EQ(out.size(), in.size());
  for (const auto& [name, t] : in) {
    ASSERT_TRUE(out.count(name)) << name;
    EXPECT_EQ(out.at(name).scalar_type(), t.scalar_type()) << name;
    EXPECT_TRUE(torch::equal(out.at(name), t)) << name;
  }
}

TEST(Safetensors, WriterAlignsDataAndPadsHeaderWithSpaces) {
  const auto t = torch::ones({3});
  const std::string bytes = serialize_safetensors({{"x", "F32", {3}, t.data_ptr(), 12}}, {{"format", "pt"}});
  const auto h = parse_safetensors_header(bytes.data(), bytes.size(), "mem");
  EXPECT_EQ(h.data_start % 8, 0u);
  EXPECT_EQ(h.metadata.at("format"), "pt");
  EXPECT_EQ(bytes[h.data_start - 1] == ' ' || bytes[h.data_start - 1] == '}', true);
}

TEST(Safetensors, RejectsTruncatedAndInconsistentFiles) {
  expect_invalid("", "8-byte header length");
  expect_invalid(std::string("\x05\0\0\0", 4), "8-byte header length");
  expect_invalid(file_with_header("{}", 0).substr(0, 9), "past the end");
  expect_invalid(file_with_header("[1, 2]", 0), "does not start with '{'");
  expect_invalid(file_with_header("{\"a\": ", 0), "not valid JSON");
  const std::string ok = R"({"a":{"dtype":"F32","shape":[2],"data_offsets":[0,8]}})";
  EXPECT_NO_THROW(parse_safetensors_header(file_with_header(ok, 8).data(), file_with_header(ok, 8).size(), "t"));
  expect_invalid(file_with_header(ok, 4), "truncated");
  expect_invalid(file_with_header(ok, 12), "trailing bytes");
  expect_invalid(file_with_header(R"({"a":{"dtype":"F32","shape":[3],"data_offsets":[0,8]}})", 8), "need 12");
  expect_invalid(file_with_header(R"({"a":{"dtype":"Q4","shape":[2],"data_offsets":[0,8]}})", 8), "unsupported dtype");
  expect_invalid(file_with_header(R"({"a":{"dtype":"F32","shape":[-2],"data_offsets":[0,8]}})", 8), "non-negative");
  expect_invalid(file_with_header(R"({"a":{"dtype":"F32","shape":[2]}})", 8), "data_offsets");
  expect_invalid(file_with_header(R"({"a":{"dtype":"F32","shape":[2],"data_offsets":[8,0]}})", 8), "before the begin");
  expect_invalid(file_with_header(R"({"a":{"dtype":"F32","shape":[1],"data_offsets":[0,4]},)"
                                  R"("b":{"dtype":"F32","shape":[1],"data_offsets":[8,12]}})", 12), "gap");
  expect_invalid(file_with_header(R"({"a":{"dtype":"F32","shape":[2],"data_offsets":[0,8]},)"
                                  R"("b":{"dtype":"F32","shape":[1],"data_offsets":[4,8]}})", 8), "overlap");
  expect_invalid(file_with_header(R"({"__metadata__":{"k":1}})", 0), "metadata values must be strings");
  // 2^61 F64 elements: the element count passes, its byte size (2^64) wraps to 0 and would match [0, 0].
  expect_invalid(file_with_header(R"({"a":{"dtype":"F64","shape":[2305843009213693952],"data_offsets":[0,0]}})", 0),
                 "exceeds 64 bits");
  std::string huge(8, '\0');
  huge[4] = 0x10;  // 2^36-byte header
  expect_invalid(huge, "100 MB");
}

TEST(Safetensors, TruncatedFileOnDiskFailsCleanly) {
  const std::string dir = russ::model::testing::temp_dir("sttrunc");
  save_safetensors(dir + "/x.safetensors", {{"w", torch::randn({16, 16})}});
  const std::string bytes = russ::read_file(dir + "/x.safetensors");
  for (size_t cut : {size_t(0), size_t(3), size_t(20), bytes.size() / 2, bytes.size() - 1}) {
    russ::write_file_atomic(dir + "/cut.safetensors", bytes.substr(0, cut));
    EXPECT_THROW(load_safetensors(dir + "/cut.safetensors"), russ::Error) << "cut at " << cut;
  }
  EXPECT_THROW(load_safetensors(dir + "/absent.safetensors"), russ::Error);
}
