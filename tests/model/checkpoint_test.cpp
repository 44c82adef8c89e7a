// Checkpoints: HF model directories and PEFT adapters round-trip bit-exactly; wrong or damaged files are errors.
#include <gtest/gtest.h>

#include <sys/stat.h>

#include <filesystem>

#include "common/error.h"
#include "common/files.h"
#include "common/source_map.h"
#include "model/checkpoint.h"
#include "model/safetensors.h"
#include "tests/model/test_util.h"

using namespace russ::model;
using russ::model::testing::temp_dir;
using russ::model::testing::tiny_config;

namespace {

CausalLM random_model(const ModelConfig& c, uint64_t seed = 1) {
  CausalLM m(c);
  m->init_weights(seed, 0.2);
  m->eval();
  return m;
}

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const russ::Error& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST(Checkpoint, SavePretrainedThenLoadGivesIdenticalLogits) {
  for (const std::string type : {"qwen3", "llama"}) {
    const std::string dir = temp_dir("hf_" + type);
    CausalLM m = random_model(tiny_config(type, 700));
    SaveOptions so;
    so.tokenizer = &russ::model::testing::protocol_tokenizer();
    save_pretrained(m, dir, so);
    for (const char* f : {"config.json", "generation_config.json", "model.safetensors", "tokenizer.model",
                          "tokenizer_config.json", "special_tokens_map.json"})
      EXPECT_TRUE(russ::file_exists(dir + "/" + f)) << f;
    CausalLM back = load_pretrained(dir);
    EXPECT_EQ(back->config().model_type, type);
    EXPECT_EQ(back->config().eos_token_id, so.tokenizer->eos_id());
    torch::NoGradGuard g;
    const torch::Tensor ids = torch::randint(0, 700, {2, 6}, torch::kInt64);
    EXPECT_TRUE(torch::equal(m->forward(ids), back->forward(ids))) << type;
    const auto gen = russ::load_document(dir + "/generation_config.json").value;
    EXPECT_EQ(gen["eos_token_id"], nlohmann::json::array({so.tokenizer->eos_id(), so.tokenizer->piece_to_id("<|im_end|>")}));
    const auto cfg = russ::load_document(dir + "/config.json").value;
    EXPECT_EQ(cfg["architectures"][0], type == "qwen3" ? "Qwen3ForCausalLM" : "LlamaForCausalLM");
  }
}

TEST(Checkpoint, SavesBf16WhenAsked) {
  const std::string dir = temp_dir("hf_bf16");
  CausalLM m = random_model(tiny_config());
  SaveOptions so;
  so.dtype = "bfloat16";
  save_pretrained(m, dir, so);
  const std::string bytes = russ::read_file(dir + "/model.safetensors");
  const auto h = parse_safetensors_header(bytes.data(), bytes.size(), "x");
  for (const auto& e : h.tensors) EXPECT_EQ(e.dtype, "BF16") << e.name;
  EXPECT_EQ(load_pretrained(dir)->dtype(), torch::kBFloat16);
  LoadOptions lo;
  lo.dtype = "float32";
  EXPECT_EQ(load_pretrained(dir, lo)->dtype(), torch::kFloat32);
}

TEST(Checkpoint, MismatchedWeightsAreCleanErrors) {
  const std::string dir = temp_dir("hf_bad");
  CausalLM m = random_model(tiny_config());
  save_pretrained(m, dir);
  auto tensors = load_safetensors(dir + "/model.safetensors");
  // A missing tensor.
  auto missing = tensors;
  missing.erase("model.layers.1.mlp.up_proj.weight");
  EXPECT_NE(error_of([&] { assign_hf_tensors(m, missing, "ckpt"); }).find("missing"), std::string::npos);
  // A wrong shape.
  auto wrong = tensors;
  wrong["model.norm.weight"] = torch::ones({31});
  EXPECT_NE(error_of([&] { assign_hf_tensors(m, wrong, "ckpt"); }).find("shape"), std::string::npos);
  // An unexpected tensor (a Llama checkpoint has no q_norm; a Qwen3 one does).
  CausalLM llama = random_model(tiny_config("llama"));
  EXPECT_NE(error_of([&] { assign_hf_tensors(llama, tensors, "ckpt"); }).find("unexpected tensor"), std::string::npos);
  // A config.json that does not match the weights.
  auto cfg = russ::load_document(dir + "/config.json").value;
  cfg["intermediate_size"] = 80;
  russ::write_file_atomic(dir + "/config.json", cfg.dump());
  EXPECT_THROW(load_pretrained(dir), russ::Error);
  cfg["model_type"] = "gpt2";
  russ::write_file_atomic(dir + "/config.json", cfg.dump());
  EXPECT_NE(error_of([&] { load_pretrained(dir); }).find("model_type"), std::string::npos);
}

TEST(Checkpoint, AWeightOfAnIntegerDtypeOrHoldingNaNIsRefusedNamingTheTensor) {
  const std::string dir = temp_dir("hf_hostile_values");
  CausalLM m = random_model(tiny_config());
  save_pretrained(m, dir);
  const auto good = load_safetensors(dir + "/model.safetensors");
  const std::string name = "model.layers.0.mlp.up_proj.weight";
  // Stored as I32 where F32 belongs: refused, not converted (it gave ±1e10 logits).
  auto as_int = good;
  as_int[name] = good.at(name).mul(1e3).to(torch::kInt32);
  const std::string int_error = error_of([&] { assign_hf_tensors(m, as_int, "ckpt"); });
  EXPECT_NE(int_error.find("stored as I32"), std::string::npos) << int_error;
  EXPECT_NE(int_error.find(name), std::string::npos) << int_error;
  // NaN in the weights file: load_pretrained refuses it with the file and the tensor.
  auto with_nan = good;
  with_nan[name] = good.at(name).clone();
  with_nan[name].view(-1)[7] = std::numeric_limits<float>::quiet_NaN();
  save_safetensors(dir + "/model.safetensors", NamedTensors(with_nan.begin(), with_nan.end()));
  const std::string nan_error = error_of([&] { load_pretrained(dir); });
  EXPECT_NE(nan_error.find("NaN or infinite"), std::string::npos) << nan_error;
  EXPECT_NE(nan_error.find(name), std::string::npos) << nan_error;
  // Finite in F32 but beyond F16's range once loaded as F16.
  auto too_big = good;
  too_big[name] = good.at(name).clone();
  too_big[name].view(-1)[0] = 1e6f;
  CausalLM half(tiny_config(), torch::TensorOptions().dtype(torch::kFloat16));
  EXPECT_NE(error_of([&] { assign_hf_tensors(half, too_big, "ckpt"); }).find("F16's range"), std::string::npos);
  // The unchanged weights still load.
  EXPECT_NO_THROW(assign_hf_tensors(m, good, "ckpt"));
}

TEST(Checkpoint, ShardIndexMustAgreeWithTheShards) {
  const std::string src = std::string(RUSS_TEST_DATA) + "/model/tiny_llama";
  const std::string dir = temp_dir("shards");
  for (const auto& f : std::filesystem::directory_iterator(src))
    std::filesystem::copy_file(f.path(), dir + "/" + f.path().filename().string());
  EXPECT_NO_THROW(load_pretrained(dir));
  auto index = russ::load_document(dir + "/model.safetensors.index.json").value;
  const std::string some = index["weight_map"].begin().key();
  const std::string shard = index["weight_map"][some];
  index["weight_map"][some] = shard == "model-00001-of-00002.safetensors" ? "model-00002-of-00002.safetensors"
                                                                           : "model-00001-of-00002.safetensors";
  russ::write_file_atomic(dir + "/model.safetensors.index.json", index.dump());
  const std::string err = error_of([&] { load_pretrained(dir); });
  EXPECT_TRUE(err.find("not in shard") != std::string::npos || err.find("not in the index") != std::string::npos) << err;
  std::filesystem::remove(dir + "/model.safetensors.index.json");
  EXPECT_NE(error_of([&] { load_pretrained(dir); }).find("no model.safetensors"), std::string::npos);
}

TEST(Checkpoint, TruncatedModelFileIsACleanError) {
  const std::string dir = temp_dir("hf_trunc");
  CausalLM m = random_model(tiny_config());
  save_pretrained(m, dir);
  const std::string bytes = russ::read_file(dir + "/model.safetensors");
  russ::write_file_atomic(dir + "/model.safetensors", bytes.substr(0, bytes.size() - 100));
  EXPECT_NE(error_of([&] { load_pretrained(dir); }).find("truncated"), std::string::npos);
}

// Issue 22: a FIFO (or any non-regular file) named model.safetensors is refused at once instead of blocking
// the open forever waiting for a writer.
TEST(Checkpoint, AFifoInPlaceOfTheWeightsIsRefusedWithoutBlocking) {
  const std::string dir = temp_dir("hf_fifo");
  CausalLM m = random_model(tiny_config());
  save_pretrained(m, dir);
  std::filesystem::remove(dir + "/model.safetensors");
  ASSERT_EQ(::mkfifo((dir + "/model.safetensors").c_str(), 0600), 0);
  EXPECT_NE(error_of([&] { load_pretrained(dir); }).find("not a regular file"), std::string::npos);
}

TEST(Peft, AdapterRoundTripsWithPeftNamesAndShapes) {
  const std::string dir = temp_dir("peft");
  CausalLM m = random_model(tiny_config());
  LoraConfig cfg;
  cfg.r = 4;
  cfg.alpha = 8;
  cfg.target_modules = {"q_proj", "k_proj", "v_proj", "o_proj", "gate_proj"};
  m->add_lora(cfg);
  {
    torch::NoGradGuard g;
    for (auto& p : m->lora_parameters()) p.normal_(0.0, 0.1);
  }
  save_peft_adapter(m, dir, "russ/tiny");
  const auto ac = russ::load_document(dir + "/adapter_config.json").value;
  EXPECT_EQ(ac["peft_type"], "LORA");
  EXPECT_EQ(ac["r"], 4);
  EXPECT_EQ(ac["lora_alpha"], 8.0);
  EXPECT_EQ(ac["base_model_name_or_path"], "russ/tiny");
  const auto tensors = load_safetensors(dir + "/adapter_model.safetensors");
  EXPECT_EQ(tensors.size(), 2u * 5 * 2);
  EXPECT_EQ(tensors.at("base_model.model.model.layers.0.self_attn.q_proj.lora_A.weight").sizes(),
            (std::vector<int64_t>{4, 32}));
  EXPECT_EQ(tensors.at("base_model.model.model.layers.1.mlp.gate_proj.lora_B.weight").sizes(),
            (std::vector<int64_t>{64, 4}));

  CausalLM fresh = random_model(tiny_config());
  load_peft_adapter(fresh, dir);
  EXPECT_EQ(fresh->lora_config().target_modules, cfg.target_modules);
  torch::NoGradGuard g;
  const torch::Tensor ids = torch::randint(0, 128, {1, 7}, torch::kInt64);
  EXPECT_TRUE(torch::equal(m->forward(ids), fresh->forward(ids)));
}

TEST(Peft, UnsupportedOrDamagedAdaptersAreCleanErrors) {
  const std::string dir = temp_dir("peft_bad");
  CausalLM m = random_model(tiny_config());
  m->add_lora({});
  save_peft_adapter(m, dir);
  auto ac = russ::load_document(dir + "/adapter_config.json").value;
  auto with = [&](const std::string& key, const nlohmann::json& v) {
    auto c = ac;
    c[key] = v;
    russ::write_file_atomic(dir + "/adapter_config.json", c.dump());
    CausalLM fresh = random_model(tiny_config());
    return error_of([&] { load_peft_adapter(fresh, dir); });
  };
  EXPECT_NE(with("use_dora", true).find("DoRA"), std::string::npos);
  EXPECT_NE(with("peft_type", "IA3").find("LORA"), std::string::npos);
  EXPECT_NE(with("r", 8).find("shape"), std::string::npos);
  EXPECT_NE(with("target_modules", nlohmann::json::array({"q_proj"})).find("unexpected adapter tensor"), std::string::npos);
  russ::write_file_atomic(dir + "/adapter_config.json", ac.dump());
  const std::string bytes = russ::read_file(dir + "/adapter_model.safetensors");
  russ::write_file_atomic(dir + "/adapter_model.safetensors", bytes.substr(0, 40));
  CausalLM fresh = random_model(tiny_config());
  EXPECT_THROW(load_peft_adapter(fresh, dir), russ::Error);
}
