// GGUF llama / qwen2 / qwen3 checkpoints onto CausalLM and back (gguf_model.h).
#include "model/gguf_model.h"

#include <cstring>
#include <set>

#include "common/error.h"
#include "common/files.h"

namespace russ::model {
namespace {

bool ends_with(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() && s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

// GGUF tensor name → HF name for one layer's tensors (suffix after "blk.N.").
const std::vector<std::pair<std::string, std::string>>& layer_names() {
  static const std::vector<std::pair<std::string, std::string>> names = {
      {"attn_norm.weight", "input_layernorm.weight"},
      {"attn_q.weight", "self_attn.q_proj.weight"},
      {"attn_k.weight", "self_attn.k_proj.weight"},
      {"attn_v.weight", "self_attn.v_proj.weight"},
      {"attn_output.weight", "self_attn.o_proj.weight"},
      {"attn_q.bias", "self_attn.q_proj.bias"},
      {"attn_k.bias", "self_attn.k_proj.bias"},
      {"attn_v.bias", "self_attn.v_proj.bias"},
      {"attn_output.bias", "self_attn.o_proj.bias"},
      {"attn_q_norm.weight", "self_attn.q_norm.weight"},
      {"attn_k_norm.weight", "self_attn.k_norm.weight"},
      {"ffn_norm.weight", "post_attention_layernorm.weight"},
      {"ffn_gate.weight", "mlp.gate_proj.weight"},
      {"ffn_up.weight", "mlp.up_proj.weight"},
      {"ffn_down.weight", "mlp.down_proj.weight"},
  };
  return names;
}

std::string hf_name_of(const std::string& gguf_name, const std::string& where) {
  if (gguf_name == "token_embd.weight") return "model.embed_tokens.weight";
  if (gguf_name == "output_norm.weight") return "model.norm.weight";
  if (gguf_name == "output.weight") return "lm_head.weight";
  if (gguf_name.rfind("blk.", 0) == 0) {
    const size_t dot = gguf_name.find('.', 4);
    if (dot != std::string::npos) {
      const std::string layer = gguf_name.substr(4, dot - 4);
      const std::string rest = gguf_name.substr(dot + 1);
      const bool numeric = !layer.empty() && layer.size() < 6 && layer.find_first_not_of("0123456789") == std::string::npos;
      if (numeric)
        for (const auto& [g, h] : layer_names())
          if (g == rest) return "model.layers." + layer + "." + h;
    }
  }
  fail(Location{where}, "tensor '" + gguf_name + "' has no counterpart in russ's transformer",
       gguf_name == "rope_freqs.weight" ? "scaled RoPE (Llama 3.1 rope_freqs) is not supported"
                                        : "russ maps llama, qwen2 and qwen3 GGUF tensors");
}

torch::Tensor to_tensor(const GgufFile& f, const GgufTensorInfo& t) {
  std::vector<float> v = f.dequantize(t);
  torch::Tensor out = torch::empty(t.torch_shape(), torch::kFloat32);
  std::memcpy(out.data_ptr<float>(), v.data(), v.size() * sizeof(float));
  return out;
}

}  // namespace

torch::Tensor gguf_permute_qk(const torch::Tensor& w, int64_t n_head) {
  const auto rows = w.size(0);
  auto shape = w.sizes().vec();
  std::vector<int64_t> split = {n_head, 2, rows / n_head / 2};
  split.insert(split.end(), shape.begin() + 1, shape.end());
  return w.reshape(split).transpose(1, 2).reshape(shape).contiguous();
}

torch::Tensor gguf_unpermute_qk(const torch::Tensor& w, int64_t n_head) {
  const auto rows = w.size(0);
  auto shape = w.sizes().vec();
  std::vector<int64_t> split = {n_head, rows / n_head / 2, 2};
  split.insert(split.end(), shape.begin() + 1, shape.end());
  return w.reshape(split).transpose(1, 2).reshape(shape).contiguous();
}

ModelConfig gguf_model_config(const GgufFile& f) {
  const std::string& where = f.path();
  const std::string arch = f.get_string("general.architecture");
  if (arch != "llama" && arch != "qwen2" && arch != "qwen3")
    fail(Location{where}, "GGUF architecture '" + arch + "' is not supported", "russ loads llama, qwen2 and qwen3 GGUFs");
  const std::string p = arch + ".";
  auto key = [&](const std::string& k) { return p + k; };
  for (const char* k : {"attention.head_count_kv", "attention.head_count"})
    if (f.has(key(k)) && f.at(key(k)).type == GgufType::Array)
      fail(Location{where}, "'" + key(k) + "' varies per layer", "russ needs one head count for every layer");
  const std::string scaling = f.get_string_or(key("rope.scaling.type"), "none");
  if (scaling != "none" && !scaling.empty())
    fail(Location{where}, "rope scaling '" + scaling + "' is not supported", "russ implements unscaled RoPE only");
  if (f.find_tensor("rope_freqs.weight"))
    fail(Location{where}, "the file has rope_freqs.weight (scaled RoPE)", "russ implements unscaled RoPE only");

  const GgufTensorInfo* embd = f.find_tensor("token_embd.weight");
  if (!embd || embd->dims.size() != 2) fail(Location{where}, "no 2-D token_embd.weight tensor");
  const int64_t hidden = f.get_int(key("embedding_length"));
  const int64_t heads = f.get_int(key("attention.head_count"));
  nlohmann::json j;
  j["model_type"] = arch;
  j["vocab_size"] = embd->dims[1];
  j["hidden_size"] = hidden;
  j["intermediate_size"] = f.get_int(key("feed_forward_length"));
  j["num_hidden_layers"] = f.get_int(key("block_count"));
  j["num_attention_heads"] = heads;
  j["num_key_value_heads"] = f.get_int_or(key("attention.head_count_kv"), heads);
  const int64_t head_dim = f.get_int_or(key("attention.key_length"), heads > 0 ? hidden / heads : 0);
  j["head_dim"] = head_dim;
  if (f.get_int_or(key("attention.value_length"), head_dim) != head_dim)
    fail(Location{where}, "attention.value_length differs from key_length", "russ needs one head_dim");
  if (f.get_int_or(key("rope.dimension_count"), head_dim) != head_dim)
    fail(Location{where}, "rope.dimension_count differs from the head dimension (partial rotary)",
         "russ rotates the whole head_dim");
  j["rms_norm_eps"] = f.get_float(key("attention.layer_norm_rms_epsilon"));
  j["rope_theta"] = f.get_float_or(key("rope.freq_base"), 10000.0);
  j["max_position_embeddings"] = f.get_int_or(key("context_length"), 4096);
  j["tie_word_embeddings"] = f.find_tensor("output.weight") == nullptr;
  j["torch_dtype"] = "float32";
  if (arch != "qwen2") j["attention_bias"] = f.find_tensor("blk.0.attn_q.bias") != nullptr;
  for (const char* k : {"bos", "eos", "padding"}) {
    const std::string tk = std::string("tokenizer.ggml.") + k + "_token_id";
    if (f.has(tk)) j[std::string(k == std::string("padding") ? "pad" : k) + "_token_id"] = f.get_int(tk);
  }
  ModelConfig c = parse_model_config(j, where);
  if (c.max_position_embeddings <= 0) fail(Location{where}, key("context_length") + " must be positive");

  // A layer count the tensor table cannot back is refused before the expected-tensor table below is built.
  if (static_cast<uint64_t>(c.num_hidden_layers) > f.tensors().size())
    fail(Location{where}, key("block_count") + " is " + std::to_string(c.num_hidden_layers) + " but the file holds only " +
                              std::to_string(f.tensors().size()) + " tensors", "the metadata and the tensor table do not belong together");
  for (int64_t l = 0; l < c.num_hidden_layers; ++l)
    if (!f.find_tensor("blk." + std::to_string(l) + ".attn_norm.weight"))
      fail(Location{where}, "tensor 'blk." + std::to_string(l) + ".attn_norm.weight' is missing from the file (" +
                                key("block_count") + " = " + std::to_string(c.num_hidden_layers) + ")");
  // Every tensor the architecture needs, with the shape the config implies, before anything is allocated.
  std::map<std::string, std::vector<int64_t>> expected;
  expected["token_embd.weight"] = {c.vocab_size, c.hidden_size};
  expected["output_norm.weight"] = {c.hidden_size};
  if (!c.tie_word_embeddings) expected["output.weight"] = {c.vocab_size, c.hidden_size};
  for (int64_t l = 0; l < c.num_hidden_layers; ++l) {
    const std::string b = "blk." + std::to_string(l) + ".";
    expected[b + "attn_norm.weight"] = {c.hidden_size};
    expected[b + "ffn_norm.weight"] = {c.hidden_size};
    expected[b + "attn_q.weight"] = {c.q_dim(), c.hidden_size};
    expected[b + "attn_k.weight"] = {c.kv_dim(), c.hidden_size};
    expected[b + "attn_v.weight"] = {c.kv_dim(), c.hidden_size};
    expected[b + "attn_output.weight"] = {c.hidden_size, c.q_dim()};
    expected[b + "ffn_gate.weight"] = {c.intermediate_size, c.hidden_size};
    expected[b + "ffn_up.weight"] = {c.intermediate_size, c.hidden_size};
    expected[b + "ffn_down.weight"] = {c.hidden_size, c.intermediate_size};
    if (c.attention_bias) {
      expected[b + "attn_q.bias"] = {c.q_dim()};
      expected[b + "attn_k.bias"] = {c.kv_dim()};
      expected[b + "attn_v.bias"] = {c.kv_dim()};
      if (c.model_type != "qwen2") expected[b + "attn_output.bias"] = {c.hidden_size};
    }
    if (c.qk_norm) {
      expected[b + "attn_q_norm.weight"] = {c.head_dim};
      expected[b + "attn_k_norm.weight"] = {c.head_dim};
    }
  }
  for (const auto& t : f.tensors()) {
    auto it = expected.find(t.name);
    if (it == expected.end()) {
      hf_name_of(t.name, where);  // names the unsupported kind when it has no counterpart at all
      fail(Location{where}, "unexpected tensor '" + t.name + "' for this " + arch + " configuration",
           "the metadata and the tensor table do not belong together");
    }
    if (t.torch_shape() != it->second)
      fail(Location{where}, "tensor '" + t.name + "' has shape " + c10::str(c10::IntArrayRef(t.torch_shape())) +
                                " but the metadata implies " + c10::str(c10::IntArrayRef(it->second)));
  }
  for (const auto& [name, shape] : expected)
    if (!f.find_tensor(name)) fail(Location{where}, "tensor '" + name + "' is missing from the file");
  return c;
}

std::map<std::string, torch::Tensor> gguf_hf_tensors(const GgufFile& f, const ModelConfig& c) {
  std::map<std::string, torch::Tensor> out;
  for (const auto& t : f.tensors()) {
    const std::string hf = hf_name_of(t.name, f.path());
    torch::Tensor w = to_tensor(f, t);
    if (!torch::isfinite(w).all().item<bool>())
      fail(Location{f.path()}, "tensor '" + t.name + "' holds NaN or infinite values", "the file is damaged");
    // llama.cpp's converter permutes Llama-family Q/K rows for its interleaved RoPE; Qwen2/Qwen3 are stored in HF order.
    if (c.model_type == "llama" && ends_with(t.name, "attn_q.weight")) w = gguf_unpermute_qk(w, c.num_attention_heads);
    if (c.model_type == "llama" && ends_with(t.name, "attn_k.weight")) w = gguf_unpermute_qk(w, c.num_key_value_heads);
    out[hf] = std::move(w);
  }
  return out;
}

CausalLM load_gguf_model(const std::string& path, const LoadOptions& opt) {
  const GgufFile f = GgufFile::open(path);
  const ModelConfig cfg = gguf_model_config(f);
  const auto dtype = dtype_from_name(opt.dtype.empty() ? "float32" : opt.dtype);
  CausalLM model(cfg, torch::TensorOptions().dtype(dtype));
  assign_hf_tensors(model, gguf_hf_tensors(f, cfg), path);
  model->to(torch::Device(opt.device));
  model->eval();
  return model;
}

void export_gguf(CausalLM& model, const std::string& path, const GgufExportOptions& opt) {
  if (opt.type != "f16" && opt.type != "q8_0" && opt.type != "f32")
    fail(Location{"--type"}, "unknown GGUF tensor type '" + opt.type + "'", "use f16, q8_0 or f32");
  const ModelConfig& c = model->config();
  const std::string arch = c.model_type;
  const bool merge = model->has_lora() && !model->lora_merged();
  if (merge) model->merge_lora();

  std::vector<GgufWriteValue> kv;
  const std::string p = arch + ".";
  kv.push_back({"general.architecture", GgufValue::string(arch)});
  kv.push_back({"general.name", GgufValue::string(opt.name.empty() ? "russ export" : opt.name)});
  kv.push_back({"general.file_type", GgufValue::u32(opt.type == "f32" ? 0 : opt.type == "f16" ? 1 : 7)});
  kv.push_back({p + "context_length", GgufValue::u32(c.max_position_embeddings)});
  kv.push_back({p + "embedding_length", GgufValue::u32(c.hidden_size)});
  kv.push_back({p + "block_count", GgufValue::u32(c.num_hidden_layers)});
  kv.push_back({p + "feed_forward_length", GgufValue::u32(c.intermediate_size)});
  kv.push_back({p + "attention.head_count", GgufValue::u32(c.num_attention_heads)});
  kv.push_back({p + "attention.head_count_kv", GgufValue::u32(c.num_key_value_heads)});
  kv.push_back({p + "rope.freq_base", GgufValue::f32(c.rope_theta)});
  kv.push_back({p + "attention.layer_norm_rms_epsilon", GgufValue::f32(c.rms_norm_eps)});
  kv.push_back({p + "rope.dimension_count", GgufValue::u32(c.head_dim)});
  kv.push_back({p + "attention.key_length", GgufValue::u32(c.head_dim)});
  kv.push_back({p + "attention.value_length", GgufValue::u32(c.head_dim)});
  kv.push_back({p + "vocab_size", GgufValue::u32(c.vocab_size)});

  if (!opt.tokenizer_gguf.empty()) {
    const GgufFile src = GgufFile::open(opt.tokenizer_gguf);
    for (const auto& k : src.keys())
      if (k.rfind("tokenizer.", 0) == 0) kv.push_back({k, src.metadata().at(k)});
  } else {
    fail(Location{path}, "no tokenizer metadata for the GGUF",
         "pass the base model's GGUF (--tokenizer-from) so its tokenizer.ggml.* metadata is copied");
  }

  std::vector<GgufWriteTensor> tensors;
  for (const auto& [hf, w0] : model->hf_state()) {
    std::string g;
    if (hf == "model.embed_tokens.weight") g = "token_embd.weight";
    else if (hf == "model.norm.weight") g = "output_norm.weight";
    else if (hf == "lm_head.weight") g = "output.weight";
    else {
      const std::string pre = "model.layers.";
      const size_t dot = hf.find('.', pre.size());
      const std::string layer = hf.substr(pre.size(), dot - pre.size());
      const std::string rest = hf.substr(dot + 1);
      for (const auto& [gg, h] : layer_names())
        if (h == rest) g = "blk." + layer + "." + gg;
    }
    if (g.empty()) fail(Location{path}, "no GGUF name for tensor '" + hf + "'");
    torch::Tensor w = w0.detach().to(torch::kCPU, torch::kFloat32).contiguous();
    if (c.model_type == "llama" && ends_with(g, "attn_q.weight")) w = gguf_permute_qk(w, c.num_attention_heads);
    if (c.model_type == "llama" && ends_with(g, "attn_k.weight")) w = gguf_permute_qk(w, c.num_key_value_heads);
    GgufWriteTensor t;
    t.name = g;
    t.torch_shape = w.sizes().vec();
    const float* data = w.data_ptr<float>();
    const int64_t n = w.numel();
    if (w.dim() == 1 || opt.type == "f32" || (opt.type == "q8_0" && w.size(-1) % 32 != 0)) {
      t.type = static_cast<uint32_t>(GgmlType::F32);
      t.data.assign(reinterpret_cast<const char*>(data), static_cast<size_t>(n) * 4);
    } else if (opt.type == "f16") {
      t.type = static_cast<uint32_t>(GgmlType::F16);
      t.data.resize(static_cast<size_t>(n) * 2);
      for (int64_t i = 0; i < n; ++i) {
        const uint16_t h = float_to_half(data[i]);
        std::memcpy(t.data.data() + 2 * i, &h, 2);
      }
    } else {
      t.type = static_cast<uint32_t>(GgmlType::Q8_0);
      t.data = ggml_quantize_q8_0(data, n);
    }
    tensors.push_back(std::move(t));
  }
  if (merge) model->unmerge_lora();
  write_gguf(path, kv, tensors);
}

}  // namespace russ::model
