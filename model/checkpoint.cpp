// safetensors <-> torch, Hugging Face model directories and PEFT adapters.
#include "model/checkpoint.h"

#include "model/gguf_model.h"

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cstdio>
#include <set>

#include "common/error.h"
#include "common/files.h"
#include "common/source_map.h"
#include "model/bpe_tokenizer.h"
#include "model/safetensors.h"

namespace russ::model {
namespace {

// Read-only mapping of a whole file; unmapped on destruction.
class MappedFile {
 public:
  explicit MappedFile(const std::string& path) : path_(path) {
    // O_NONBLOCK: a FIFO named model.safetensors must not block the open; only regular files are mapped.
    fd_ = ::open(path.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC);
    if (fd_ < 0) fail(Location{path}, "cannot open file", "check that the path exists and is readable");
    struct stat st {};
    if (::fstat(fd_, &st) != 0 || !S_ISREG(st.st_mode)) {
      ::close(fd_);
      fd_ = -1;
      fail(Location{path}, "not a regular file", "point to the model's safetensors file");
    }
    size_ = static_cast<uint64_t>(st.st_size);
    if (size_ > 0) {
      void* p = ::mmap(nullptr, size_, PROT_READ, MAP_PRIVATE, fd_, 0);
      if (p == MAP_FAILED) {
        ::close(fd_);
        fd_ = -1;
        fail(Location{path}, "cannot map file into memory");
      }
      data_ = static_cast<const char*>(p);
    }
  }
  ~MappedFile() {
    if (data_) ::munmap(const_cast<char*>(data_), size_);
    if (fd_ >= 0) ::close(fd_);
  }
  MappedFile(const MappedFile&) = delete;
  MappedFile& operator=(const MappedFile&) = delete;
  const char* data() const { return data_ ? data_ : ""; }
  uint64_t size() const { return size_; }

 private:
  std::string path_;
  int fd_ = -1;
  const char* data_ = nullptr;
  uint64_t size_ = 0;
};

torch::ScalarType scalar_type_of(const std::string& d, const std::string& path, const std::string& name) {
  if (d == "F32") return torch::kFloat32;
  if (d == "BF16") return torch::kBFloat16;
  if (d == "F16") return torch::kFloat16;
  if (d == "F64") return torch::kFloat64;
  if (d == "I64") return torch::kInt64;
  if (d == "I32") return torch::kInt32;
  if (d == "I16") return torch::kInt16;
  if (d == "I8") return torch::kInt8;
  if (d == "U8") return torch::kUInt8;
  if (d == "BOOL") return torch::kBool;
  fail(Location{path, 0, 0, "/" + name}, "tensor '" + name + "' has dtype " + d + ", which russ cannot load");
}

std::string st_dtype(torch::ScalarType t) {
  switch (t) {
    case torch::kFloat32: return "F32";
    case torch::kBFloat16: return "BF16";
    case torch::kFloat16: return "F16";
    case torch::kFloat64: return "F64";
    case torch::kInt64: return "I64";
    case torch::kInt32: return "I32";
    case torch::kInt16: return "I16";
    case torch::kInt8: return "I8";
    case torch::kUInt8: return "U8";
    case torch::kBool: return "BOOL";
    default: fail(std::string("cannot write a tensor of dtype ") + c10::toString(t) + " to safetensors");
  }
}

std::string join_path(const std::string& dir, const std::string& name) { return dir + "/" + name; }

// A weight read from a file, before it is copied into a parameter: stored as a floating type (an integer or
// bool tensor where a weight belongs is a broken or foreign file, not something to convert) and, once in the
// parameter's own type, finite (NaN / infinity in the file, or an F32 value beyond F16's range).
void check_weight_dtype(const torch::Tensor& t, const std::string& file, const std::string& name) {
  if (!t.is_floating_point())
    fail(Location{file, 0, 0, "/" + name},
         "tensor '" + name + "' is stored as " + st_dtype(t.scalar_type()) + ", but a weight must be F32, F16, BF16 or F64",
         "the file is damaged or was not written for this model");
}
void check_weight_finite(const torch::Tensor& p, const std::string& file, const std::string& name) {
  if (!torch::isfinite(p).all().item<bool>())
    fail(Location{file, 0, 0, "/" + name},
         "tensor '" + name + "' holds NaN or infinite values" +
             std::string(p.scalar_type() == torch::kFloat16 ? " (in F16; a value may exceed F16's range)" : ""),
         "the file is damaged, or load it in another dtype");
}

nlohmann::json read_json_file(const std::string& path) { return load_document(path).value; }

}  // namespace

std::map<std::string, torch::Tensor> load_safetensors(const std::string& path) {
  const MappedFile file(path);
  const SafetensorsHeader h = parse_safetensors_header(file.data(), file.size(), path);
  std::map<std::string, torch::Tensor> out;
  for (const auto& e : h.tensors) {
    const auto type = scalar_type_of(e.dtype, path, e.name);
    void* ptr = const_cast<char*>(file.data() + h.data_start + e.begin);
    out[e.name] = torch::from_blob(ptr, e.shape, torch::TensorOptions().dtype(type)).clone();
  }
  return out;
}

void save_safetensors(const std::string& path, const NamedTensors& tensors,
                      const std::map<std::string, std::string>& metadata, std::optional<torch::ScalarType> dtype) {
  std::vector<torch::Tensor> keep;
  std::vector<SafetensorsBlob> blobs;
  keep.reserve(tensors.size());
  for (const auto& [name, t] : tensors) {
    torch::Tensor c = t.detach().to(torch::kCPU);
    if (dtype && c.is_floating_point()) c = c.to(*dtype);
    c = c.contiguous();
    keep.push_back(c);
    blobs.push_back({name, st_dtype(c.scalar_type()), c.sizes().vec(), c.data_ptr(),
                     static_cast<uint64_t>(c.numel()) * c.element_size()});
  }
  write_file_atomic(path, serialize_safetensors(std::move(blobs), metadata));
}

std::map<std::string, torch::Tensor> load_checkpoint_tensors(const std::string& dir) {
  const std::string single = join_path(dir, "model.safetensors");
  if (file_exists(single)) return load_safetensors(single);
  const std::string index_path = join_path(dir, "model.safetensors.index.json");
  if (!file_exists(index_path))
    fail(Location{dir}, "no model.safetensors or model.safetensors.index.json in the model directory",
         "point --model at a Hugging Face model directory");
  const nlohmann::json index = read_json_file(index_path);
  if (!index.contains("weight_map") || !index["weight_map"].is_object())
    fail(Location{index_path, 0, 0, "/weight_map"}, "the shard index has no weight_map object");
  std::map<std::string, std::set<std::string>> by_shard;
  for (auto it = index["weight_map"].begin(); it != index["weight_map"].end(); ++it) {
    if (!it.value().is_string()) fail(Location{index_path, 0, 0, "/weight_map/" + it.key()}, "shard name must be a string");
    const std::string shard = it.value().get<std::string>();
    if (shard.find('/') != std::string::npos || shard.find("..") != std::string::npos)
      fail(Location{index_path, 0, 0, "/weight_map/" + it.key()}, "shard name '" + shard + "' leaves the directory");
    by_shard[shard].insert(it.key());
  }
  std::map<std::string, torch::Tensor> out;
  for (const auto& [shard, names] : by_shard) {
    const std::string shard_path = join_path(dir, shard);
    auto tensors = load_safetensors(shard_path);
    for (const auto& n : names)
      if (!tensors.count(n))
        fail(Location{index_path, 0, 0, "/weight_map/" + n}, "tensor '" + n + "' is not in shard " + shard,
             "the index and the shards disagree; re-export the checkpoint");
    for (auto& [n, t] : tensors) {
      if (!names.count(n))
        fail(Location{shard_path, 0, 0, "/" + n}, "tensor '" + n + "' is in the shard but not in the index");
      out[n] = std::move(t);
    }
  }
  return out;
}

void assign_hf_tensors(CausalLM& model, const std::map<std::string, torch::Tensor>& tensors, const std::string& where) {
  torch::NoGradGuard no_grad;
  std::map<std::string, torch::Tensor> params;
  for (auto& [n, p] : model->hf_state()) params[n] = p;
  std::set<std::string> filled;
  for (const auto& [name, t] : tensors) {
    auto it = params.find(name);
    if (it == params.end()) {
      if (name == "lm_head.weight" && model->config().tie_word_embeddings) continue;
      if (name.size() > 20 && name.compare(name.size() - 20, 20, "rotary_emb.inv_freq") == 0) continue;
      fail(Location{where, 0, 0, "/" + name}, "unexpected tensor '" + name + "' for a " + model->config().model_type + " model",
           "check model_type and tie_word_embeddings in config.json");
    }
    if (t.sizes() != it->second.sizes())
      fail(Location{where, 0, 0, "/" + name},
           "tensor '" + name + "' has shape " + c10::str(t.sizes()) + " but the config implies " + c10::str(it->second.sizes()),
           "config.json and the weights do not belong together");
    check_weight_dtype(t, where, name);
    it->second.copy_(t);
    check_weight_finite(it->second, where, name);
    filled.insert(name);
  }
  for (const auto& [name, p] : params)
    if (!filled.count(name))
      fail(Location{where, 0, 0, "/" + name}, "tensor '" + name + "' is missing from the checkpoint",
           name == "lm_head.weight" ? "set tie_word_embeddings=true if the output head shares the embedding" : "");
}

CausalLM load_pretrained(const std::string& dir, const LoadOptions& opt) {
  if (is_gguf_path(dir)) return load_gguf_model(dir, opt);
  const ModelConfig cfg = load_model_config(join_path(dir, "config.json"));
  const auto dtype = dtype_from_name(opt.dtype.empty() ? cfg.torch_dtype : opt.dtype);
  CausalLM model(cfg, torch::TensorOptions().dtype(dtype));
  assign_hf_tensors(model, load_checkpoint_tensors(dir), dir);
  model->to(torch::Device(opt.device));
  model->eval();
  return model;
}

Tokenizer load_tokenizer_for(const std::string& model_path) {
  if (!is_gguf_path(model_path) && !file_exists(join_path(model_path, "tokenizer.model")) &&
      !file_exists(join_path(model_path, "tokenizer.json")))
    fail(Location{model_path}, "the model directory has neither tokenizer.json nor tokenizer.model",
         "a model directory ships its tokenizer; `russ tokenizer train` makes a SentencePiece one");
  return Tokenizer::load(model_path);  // a .gguf's own, else the directory's tokenizer.model, then tokenizer.json
}

// A byte-level BPE tokenizer as transformers' PreTrainedTokenizerFast reads it: tokenizer.json, the special
// tokens in tokenizer_config.json and special_tokens_map.json. A tokenizer.model left from an earlier save is
// removed (Tokenizer::load prefers it in a directory).
namespace {
void write_bpe_tokenizer_files(const BpeTokenizer& b, const std::string& dir, int64_t max_length) {
  write_file_atomic(join_path(dir, "tokenizer.json"), b.to_tokenizer_json());
  nlohmann::json tc = nlohmann::json::parse(b.tokenizer_config_json());
  tc["model_max_length"] = max_length;
  write_file_atomic(join_path(dir, "tokenizer_config.json"), tc.dump(2) + "\n");
  const nlohmann::json stm = {{"bos_token", tc["bos_token"]}, {"eos_token", tc["eos_token"]},
                              {"unk_token", tc["unk_token"]}, {"pad_token", tc["pad_token"]}};
  write_file_atomic(join_path(dir, "special_tokens_map.json"), stm.dump(2) + "\n");
  std::remove(join_path(dir, "tokenizer.model").c_str());
}
}  // namespace

void save_pretrained(CausalLM& model, const std::string& dir, const SaveOptions& opt) {
  make_dirs(dir);
  ModelConfig cfg = model->config();
  const auto dtype = opt.dtype.empty() ? model->dtype() : dtype_from_name(opt.dtype);
  cfg.torch_dtype = dtype_name(dtype);
  if (opt.tokenizer) {
    if (opt.tokenizer->vocab_size() > cfg.vocab_size)
      fail(Location{dir}, "tokenizer has " + std::to_string(opt.tokenizer->vocab_size()) +
                              " tokens but the model's vocab_size is " + std::to_string(cfg.vocab_size));
    cfg.bos_token_id = opt.tokenizer->bos_id();
    cfg.eos_token_id = opt.tokenizer->eos_id();
    cfg.pad_token_id = opt.tokenizer->pad_id();
  }
  write_file_atomic(join_path(dir, "config.json"), model_config_to_json(cfg).dump(2) + "\n");
  nlohmann::json gen = {{"_from_model_config", true}};
  if (cfg.bos_token_id >= 0) gen["bos_token_id"] = cfg.bos_token_id;
  if (cfg.eos_token_id >= 0) gen["eos_token_id"] = cfg.eos_token_id;
  // the chat models end a turn with <|im_end|>: transformers' generate() must stop there too, as russ does
  if (opt.tokenizer && cfg.eos_token_id >= 0) {
    const int im_end = opt.tokenizer->piece_to_id("<|im_end|>");
    if (im_end >= 0 && im_end != cfg.eos_token_id) gen["eos_token_id"] = nlohmann::json::array({cfg.eos_token_id, im_end});
  }
  if (cfg.pad_token_id >= 0) gen["pad_token_id"] = cfg.pad_token_id;
  write_file_atomic(join_path(dir, "generation_config.json"), gen.dump(2) + "\n");
  save_safetensors(join_path(dir, "model.safetensors"), model->hf_state(), {{"format", "pt"}}, dtype);
  if (opt.tokenizer && opt.tokenizer->is_bpe()) {
    write_bpe_tokenizer_files(*opt.tokenizer->bpe(), dir, cfg.max_position_embeddings);
  } else if (opt.tokenizer) {
    const Tokenizer& t = *opt.tokenizer;
    opt.tokenizer->save(join_path(dir, "tokenizer.model"));
    nlohmann::json added = nlohmann::json::object();
    for (const auto& s : default_special_symbols()) {
      const int id = t.piece_to_id(s);
      if (id >= 0)
        added[std::to_string(id)] = {{"content", s},   {"lstrip", false}, {"rstrip", false}, {"normalized", false},
                                     {"single_word", false}, {"special", s.rfind("<|", 0) == 0}};
    }
    const nlohmann::json tc = {{"tokenizer_class", "LlamaTokenizer"},
                               {"add_bos_token", false},
                               {"add_eos_token", false},
                               {"add_prefix_space", false},
                               {"legacy", true},
                               {"bos_token", t.id_to_piece(t.bos_id())},
                               {"eos_token", t.id_to_piece(t.eos_id())},
                               {"unk_token", t.id_to_piece(t.unk_id())},
                               {"pad_token", t.id_to_piece(t.pad_id())},
                               {"clean_up_tokenization_spaces", false},
                               {"model_max_length", cfg.max_position_embeddings},
                               {"added_tokens_decoder", added}};
    write_file_atomic(join_path(dir, "tokenizer_config.json"), tc.dump(2) + "\n");
    const nlohmann::json stm = {{"bos_token", t.id_to_piece(t.bos_id())}, {"eos_token", t.id_to_piece(t.eos_id())},
                                {"unk_token", t.id_to_piece(t.unk_id())}, {"pad_token", t.id_to_piece(t.pad_id())}};
    write_file_atomic(join_path(dir, "special_tokens_map.json"), stm.dump(2) + "\n");
  }
}

void save_peft_adapter(CausalLM& model, const std::string& dir, const std::string& base_model_name) {
  if (!model->has_lora()) fail(Location{dir}, "the model has no LoRA adapters to save");
  if (model->lora_merged()) fail(Location{dir}, "LoRA adapters are merged", "unmerge before saving the adapter");
  make_dirs(dir);
  const LoraConfig& c = model->lora_config();
  const nlohmann::json cfg = {{"peft_type", "LORA"},
                              {"task_type", "CAUSAL_LM"},
                              {"base_model_name_or_path", base_model_name.empty() ? nlohmann::json() : nlohmann::json(base_model_name)},
                              {"revision", nullptr},
                              {"r", c.r},
                              {"lora_alpha", c.alpha},
                              {"lora_dropout", c.dropout},
                              {"target_modules", c.target_modules},
                              {"bias", "none"},
                              {"fan_in_fan_out", false},
                              {"use_rslora", c.use_rslora},
                              {"use_dora", false},
                              {"modules_to_save", nullptr},
                              {"init_lora_weights", true},
                              {"rank_pattern", nlohmann::json::object()},
                              {"alpha_pattern", nlohmann::json::object()},
                              {"layers_to_transform", nullptr},
                              {"layers_pattern", nullptr},
                              {"inference_mode", true}};
  NamedTensors tensors;
  for (auto& [path, lin] : model->linear_layers()) {
    if (!lin->has_adapter()) continue;
    tensors.emplace_back("base_model.model." + path + ".lora_A.weight", lin->lora_A);
    tensors.emplace_back("base_model.model." + path + ".lora_B.weight", lin->lora_B);
  }
  save_safetensors(join_path(dir, "adapter_model.safetensors"), tensors);
  write_file_atomic(join_path(dir, "adapter_config.json"), cfg.dump(2) + "\n");
}

LoraConfig read_peft_config(const std::string& path) {
  const Document doc = load_document(path);
  const nlohmann::json& j = doc.value;
  auto bad = [&](const std::string& key, const std::string& what) {
    fail(doc.at("/" + key), what, "russ loads plain LoRA adapters (peft_type LORA, no DoRA, no per-module patterns)");
  };
  if (!j.is_object() || j.value("peft_type", "") != "LORA") bad("peft_type", "peft_type must be \"LORA\"");
  LoraConfig c;
  try {
    c.r = j.value("r", int64_t(8));
    c.alpha = j.value("lora_alpha", double(8));
    c.dropout = j.value("lora_dropout", 0.0);
    c.use_rslora = j.value("use_rslora", false);
  } catch (const nlohmann::json::exception&) {
    bad("r", "r, lora_alpha, lora_dropout and use_rslora must be numbers/booleans");
  }
  if (j.contains("target_modules")) {
    const auto& t = j["target_modules"];
    if (t.is_string() && t.get<std::string>() == "all-linear") {
      // keep the default list
    } else if (t.is_array()) {
      c.target_modules.clear();
      for (const auto& m : t) c.target_modules.push_back(m.get<std::string>());
    } else {
      bad("target_modules", "target_modules must be a list of module names or \"all-linear\"");
    }
  }
  if (j.value("fan_in_fan_out", false)) bad("fan_in_fan_out", "fan_in_fan_out=true is not supported");
  if (j.value("use_dora", false)) bad("use_dora", "DoRA adapters are not supported");
  if (j.contains("bias") && j["bias"] != "none") bad("bias", "only bias=\"none\" is supported");
  for (const char* k : {"rank_pattern", "alpha_pattern"})
    if (j.contains(k) && j[k].is_object() && !j[k].empty()) bad(k, std::string(k) + " must be empty");
  for (const char* k : {"layers_to_transform", "modules_to_save"})
    if (j.contains(k) && !j[k].is_null()) bad(k, std::string(k) + " must be null");
  return c;
}

void load_peft_adapter(CausalLM& model, const std::string& dir) {
  const std::string cfg_path = join_path(dir, "adapter_config.json");
  const std::string st_path = join_path(dir, "adapter_model.safetensors");
  const LoraConfig cfg = read_peft_config(cfg_path);
  auto tensors = load_safetensors(st_path);
  model->add_lora(cfg);
  torch::NoGradGuard no_grad;
  std::set<std::string> used;
  for (auto& [path, lin] : model->linear_layers()) {
    if (!lin->has_adapter()) continue;
    for (const auto& [suffix, param] : {std::pair<std::string, torch::Tensor>{".lora_A.weight", lin->lora_A},
                                        std::pair<std::string, torch::Tensor>{".lora_B.weight", lin->lora_B}}) {
      const std::string name = "base_model.model." + path + suffix;
      const auto it = tensors.find(name);
      if (it == tensors.end())
        fail(Location{st_path, 0, 0, "/" + name}, "adapter tensor '" + name + "' is missing",
             "adapter_config.json's target_modules and the tensors disagree");
      if (it->second.sizes() != param.sizes())
        fail(Location{st_path, 0, 0, "/" + name},
             "adapter tensor '" + name + "' has shape " + c10::str(it->second.sizes()) + ", expected " +
                 c10::str(param.sizes()),
             "the adapter was trained for a different base model or rank");
      check_weight_dtype(it->second, st_path, name);
      param.copy_(it->second);
      check_weight_finite(param, st_path, name);
      used.insert(name);
    }
  }
  for (const auto& [name, t] : tensors)
    if (!used.count(name))
      fail(Location{st_path, 0, 0, "/" + name}, "unexpected adapter tensor '" + name + "'",
           "russ adapts q/k/v/o and gate/up/down projections only");
}

}  // namespace russ::model
