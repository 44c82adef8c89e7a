// russ tokenizer train|encode|decode and russ model info|init|logits|generate — thin front ends over model/.
#include <cstdio>
#include <fstream>
#include <iostream>
#include <map>
#include <optional>

#include "app/commands.h"
#include "common/error.h"
#include "common/files.h"
#include "common/source_map.h"
#include "common/text.h"
#include "model/checkpoint.h"
#include "model/gguf.h"
#include "model/gguf_model.h"
#include "model/generate.h"
#include "model/runtime.h"
#include "model/tokenizer.h"

namespace russ::app {
namespace {

std::vector<int> parse_ids(const std::string& s) {
  std::vector<int> ids;
  for (const auto& part : text::split(s, ',')) {
    const std::string t = text::trim(part);
    if (t.empty()) continue;
    try {
      size_t used = 0;
      ids.push_back(std::stoi(t, &used));
      if (used != t.size()) throw std::invalid_argument(t);
    } catch (const std::exception&) {
      fail(Location{"--ids"}, "'" + t + "' is not an integer token id", "write ids as 5,17,3");
    }
  }
  if (ids.empty()) fail(Location{"--ids"}, "no token ids given", "write ids as 5,17,3");
  return ids;
}

std::string join_ids(const std::vector<int>& ids) {
  std::string out;
  for (size_t i = 0; i < ids.size(); ++i) out += (i ? "," : "") + std::to_string(ids[i]);
  return out;
}

// Corpus lines: plain text files give one document per line; .jsonl files give the "text" field of each line.
std::vector<std::string> read_corpus(const std::vector<std::string>& files) {
  std::vector<std::string> out;
  for (const auto& f : files) {
    const std::string data = read_file(f);
    int line_no = 0;
    for (const auto& line : text::split(data, '\n')) {
      ++line_no;
      if (text::trim(line).empty()) continue;
      if (!text::ends_with(f, ".jsonl")) {
        out.push_back(line);
        continue;
      }
      nlohmann::json j;
      try {
        j = nlohmann::json::parse(line);
      } catch (const nlohmann::json::exception&) {
        fail(Location{f, line_no}, "not a JSON line", "a .jsonl corpus holds one {\"text\": ...} object per line");
      }
      if (!j.contains("text") || !j["text"].is_string())
        fail(Location{f, line_no}, "JSON line has no string \"text\"");
      out.push_back(j["text"].get<std::string>());
    }
  }
  return out;
}

void cmd_info(const std::string& dir) {
  const bool gguf = model::is_gguf_path(dir);
  std::optional<model::GgufFile> file;
  if (gguf) file = model::GgufFile::open(dir);
  const model::ModelConfig c = gguf ? model::gguf_model_config(*file) : model::load_model_config(dir + "/config.json");
  model::CausalLM m = model::load_pretrained(dir);
  std::printf("%s: %s (%s)\n", dir.c_str(), c.model_type.c_str(),
              model::model_config_to_json(c)["architectures"][0].get<std::string>().c_str());
  std::printf("  parameters   %lld (%s)\n", static_cast<long long>(m->num_parameters()),
              gguf ? "dequantised to float32" : c.torch_dtype.c_str());
  std::printf("  vocab        %lld\n  hidden       %lld\n  intermediate %lld\n  layers       %lld\n",
              (long long)c.vocab_size, (long long)c.hidden_size, (long long)c.intermediate_size,
              (long long)c.num_hidden_layers);
  std::printf("  heads        %lld query / %lld key-value, head_dim %lld\n", (long long)c.num_attention_heads,
              (long long)c.num_key_value_heads, (long long)c.head_dim);
  std::printf("  rope_theta   %s\n  tied head    %s\n  q/k norm     %s\n", text::fmt_num(c.rope_theta).c_str(),
              c.tie_word_embeddings ? "yes" : "no", c.qk_norm ? "yes" : "no");
  if (gguf) {
    std::map<std::string, int> types;
    for (const auto& t : file->tensors()) ++types[model::ggml_type_name(t.type)];
    std::string list;
    for (const auto& [t, n] : types) list += (list.empty() ? "" : ", ") + std::to_string(n) + " " + t;
    std::printf("  gguf         version %u, %zu metadata keys, %zu tensors (%s)\n", file->version(), file->keys().size(),
                file->tensors().size(), list.c_str());
    std::printf("  chat         %s\n", file->has("tokenizer.chat_template") ? "tokenizer.chat_template present" : "no template");
  }
  if (gguf || file_exists(dir + "/tokenizer.model") || file_exists(dir + "/tokenizer.json")) {
    const auto tok = model::load_tokenizer_for(dir);
    std::printf("  tokenizer    %d tokens\n", tok.vocab_size());
  }
  if (!gguf && file_exists(dir + "/adapter_config.json")) std::printf("  adapter      adapter_config.json present\n");
}

// Logits [L, V] as a NumPy .npy file (float32, C order): 10 k-row logits are too large for JSON.
void write_npy(const std::string& path, const torch::Tensor& lg) {
  std::string header = "{'descr': '<f4', 'fortran_order': False, 'shape': (" + std::to_string(lg.size(0)) + ", " +
                       std::to_string(lg.size(1)) + "), }";
  const size_t total = 10 + header.size() + 1;
  header += std::string((64 - total % 64) % 64, ' ') + "\n";
  std::string out = std::string("\x93NUMPY\x01\x00", 8);
  out += static_cast<char>(header.size() & 0xff);
  out += static_cast<char>(header.size() >> 8);
  out += header;
  out.append(static_cast<const char*>(lg.data_ptr()), static_cast<size_t>(lg.numel()) * 4);
  write_file_atomic(path, out);
}

}  // namespace

void configure_runtime() { model::configure_runtime(); }

void register_tokenizer(CLI::App& app) {
  auto* t = app.add_subcommand("tokenizer", "Train SentencePiece tokenizers; apply them and byte-level BPE ones");
  t->require_subcommand(1);

  auto* train = t->add_subcommand("train", "Train a tokenizer (protocol tags and chat markers as single tokens)");
  static std::vector<std::string> inputs, symbols;
  static std::string out, type = "bpe";
  static int vocab = 4000;
  train->add_option("--input", inputs, "Corpus files: one document per line, or .jsonl with a \"text\" field")
      ->required();
  train->add_option("--out", out, "Where to write the .model file")->required();
  train->add_option("--vocab-size", vocab, "Vocabulary size (a soft limit for small corpora)");
  train->add_option("--model-type", type, "bpe or unigram")->check(CLI::IsMember({"bpe", "unigram"}));
  train->add_option("--symbol", symbols, "Extra user-defined symbols, each kept as one token");
  train->callback([] {
    model::TokenizerTrainOptions opt;
    opt.vocab_size = vocab;
    opt.model_type = type;
    opt.extra_symbols = symbols;
    const auto tok = model::Tokenizer::train(read_corpus(inputs), opt);
    tok.save(out);
    std::printf("wrote %s (%d pieces)\n", out.c_str(), tok.vocab_size());
  });

  // --model: a tokenizer.model, a tokenizer.json, a .gguf, or a directory holding tokenizer.model or tokenizer.json.
  static std::string model_path, text_in, file_in, ids_in;
  static bool pieces = false, as_json = false, add_special = false;
  const char* model_help = "tokenizer.model, tokenizer.json, .gguf, or a directory holding one";
  auto* enc = t->add_subcommand("encode", "Print the token ids (or pieces) of a text");
  enc->add_option("--model", model_path, model_help)->required();
  auto* text_opt = enc->add_option("--text", text_in, "Text to encode");
  auto* file_opt = enc->add_option("--file", file_in, "Encode this file's whole content instead of --text");
  text_opt->excludes(file_opt);
  enc->add_flag("--pieces", pieces, "Print pieces instead of ids");
  enc->add_flag("--json", as_json, "Print the ids (or pieces) as one JSON array");
  enc->add_flag("--add-special", add_special, "Add the bos/eos tokens the tokenizer's configuration adds");
  enc->callback([text_opt, file_opt] {
    if (text_opt->count() + file_opt->count() != 1)
      fail(Location{"russ tokenizer encode"}, "give the text to encode", "pass --text TEXT or --file PATH");
    const auto tok = model::Tokenizer::load(model_path);
    const std::string input = file_opt->count() ? read_file(file_in) : text_in;
    const std::vector<int> ids = tok.encode(input, add_special);
    if (pieces) {
      std::vector<std::string> names = tok.encode_pieces(input);
      if (add_special) {
        names.clear();
        for (int id : ids) names.push_back(tok.id_to_piece(id));
      }
      if (as_json) std::cout << nlohmann::json(names).dump() << "\n";
      else std::cout << text::join(names, " ") << "\n";
    } else {
      std::cout << (as_json ? nlohmann::json(ids).dump() : join_ids(ids)) << "\n";
    }
  });
  auto* dec = t->add_subcommand("decode", "Print the text of comma-separated token ids");
  dec->add_option("--model", model_path, model_help)->required();
  dec->add_option("--ids", ids_in, "Token ids, e.g. 5,17,3")->required();
  dec->callback([] {
    const auto tok = model::Tokenizer::load(model_path);
    std::cout << tok.decode(parse_ids(ids_in)) << "\n";
  });
}

void register_model(CLI::App& app) {
  auto* m = app.add_subcommand("model", "Inspect, create and run Hugging Face-format Qwen3/Llama models");
  m->require_subcommand(1);

  static std::string dir;
  auto* info = m->add_subcommand("info", "Print a model directory's architecture and size");
  info->add_option("dir", dir, "Model directory (config.json + model.safetensors) or a .gguf file")->required();
  info->callback([] { cmd_info(dir); });

  static std::string config_path, tokenizer_path, out_dir;
  static uint64_t seed = 0;
  auto* init = m->add_subcommand("init", "Write a randomly initialised model directory from a config.json");
  init->add_option("--config", config_path, "Hugging Face config.json (qwen3 or llama)")->required();
  init->add_option("--tokenizer", tokenizer_path, "tokenizer.model to ship with it (sets the token ids)");
  init->add_option("--out", out_dir, "Output model directory")->required();
  init->add_option("--seed", seed, "Initialisation seed");
  init->callback([] {
    const auto cfg = model::load_model_config(config_path);
    model::CausalLM net(cfg, torch::TensorOptions().dtype(model::dtype_from_name(cfg.torch_dtype)));
    net->init_weights(seed);
    model::SaveOptions so;
    std::optional<model::Tokenizer> tok;
    if (!tokenizer_path.empty()) {
      tok = model::Tokenizer::load(tokenizer_path);
      so.tokenizer = &*tok;
    }
    model::save_pretrained(net, out_dir, so);
    std::printf("wrote %s (%lld parameters)\n", out_dir.c_str(), static_cast<long long>(net->num_parameters()));
  });

  static std::string ids, out_file;
  auto* logits = m->add_subcommand("logits", "Write fp32 logits of a token sequence as {\"logits\": [[...], ...]} (or .npy)");
  logits->add_option("--model", dir, "Model directory or .gguf file")->required();
  logits->add_option("--ids", ids, "Token ids, e.g. 5,17,3")->required();
  logits->add_option("--out", out_file, "Output file: JSON, or a NumPy array [L, V] when it ends in .npy")->required();
  logits->callback([] {
    model::CausalLM net = model::load_pretrained(dir);
    const auto v = parse_ids(ids);
    torch::NoGradGuard no_grad;
    const torch::Tensor t = torch::tensor(std::vector<int64_t>(v.begin(), v.end())).unsqueeze(0);
    for (int id : v)
      if (id < 0 || id >= net->config().vocab_size)
        fail(Location{"--ids"}, "token id " + std::to_string(id) + " is outside the vocabulary of " +
                                    std::to_string(net->config().vocab_size));
    const torch::Tensor lg = net->forward(t)[0].to(torch::kFloat32).contiguous();
    if (!torch::isfinite(lg).all().item<bool>())
      fail(Location{dir}, "the model produced NaN or infinite logits", "check rope_theta, rms_norm_eps and the weights");
    if (text::ends_with(out_file, ".npy")) return write_npy(out_file, lg);
    nlohmann::json rows = nlohmann::json::array();
    for (int64_t i = 0; i < lg.size(0); ++i) {
      const float* p = lg[i].data_ptr<float>();
      rows.push_back(std::vector<float>(p, p + lg.size(1)));
    }
    write_file_atomic(out_file, nlohmann::json{{"logits", rows}}.dump() + "\n");
  });

  static std::string gguf_out, gguf_type = "f16", gguf_tokenizer, gguf_adapter;
  auto* eg = m->add_subcommand("export-gguf", "Write a model (LoRA adapters merged) as a GGUF file llama.cpp loads");
  eg->add_option("--model", dir, "Model directory or .gguf file")->required();
  eg->add_option("--adapter", gguf_adapter, "PEFT LoRA adapter directory to merge in");
  eg->add_option("--out", gguf_out, "Output .gguf file")->required();
  eg->add_option("--type", gguf_type, "Matrix type: f16 (default), q8_0 or f32; norms stay F32");
  eg->add_option("--tokenizer-from", gguf_tokenizer,
                 "GGUF whose tokenizer.ggml.* metadata to copy (default: --model when it is a .gguf)");
  eg->callback([] {
    model::CausalLM net = model::load_pretrained(dir);
    if (!gguf_adapter.empty()) model::load_peft_adapter(net, gguf_adapter);
    model::GgufExportOptions o;
    o.type = gguf_type;
    o.tokenizer_gguf = !gguf_tokenizer.empty() ? gguf_tokenizer : model::is_gguf_path(dir) ? dir : "";
    o.name = "russ export of " + dir;
    model::export_gguf(net, gguf_out, o);
    std::printf("wrote %s (%s)\n", gguf_out.c_str(), gguf_type.c_str());
  });

  static std::string prompt, adapter, tools_path;
  static model::GenerationOptions gopt;
  static bool constrained = false, as_json = false, raw = false;
  auto* gen = m->add_subcommand("generate", "Generate a response to a prompt");
  gen->add_option("--model", dir, "Model directory (with its tokenizer) or .gguf file")->required();
  gen->add_option("--prompt", prompt, "Prompt text (wrapped in the ChatML user/assistant turns unless --raw)")
      ->required();
  gen->add_flag("--raw", raw, "Use the prompt text as is");
  gen->add_flag("--constrained", constrained, "Force <think>…</think><tool>{schema-valid call}</tool>");
  gen->add_option("--tools", tools_path, "Tool catalog for --constrained (default: the handbook's tools.json)");
  gen->add_option("--adapter", adapter, "PEFT LoRA adapter directory to apply");
  gen->add_option("--max-new-tokens", gopt.max_new_tokens, "Token budget");
  gen->add_option("--temperature", gopt.temperature, "0 = greedy");
  gen->add_option("--top-k", gopt.top_k, "Keep the k most likely tokens (0 = off)");
  gen->add_option("--top-p", gopt.top_p, "Nucleus sampling mass (1 = off)");
  gen->add_option("--seed", gopt.seed, "Sampling seed");
  gen->add_option("--stop", gopt.stop, "Stop strings");
  gen->add_flag("--json", as_json, "Print {text, tokens, logprobs, finish_reason} as JSON");
  gen->callback([] {
    model::CausalLM net = model::load_pretrained(dir);
    if (!adapter.empty()) model::load_peft_adapter(net, adapter);
    const auto tok = model::load_tokenizer_for(dir);
    nlohmann::json tools;
    if (constrained) {
      const std::string p = tools_path.empty() ? handbook_dir() + "/tools.json" : tools_path;
      const Document doc = load_document(p);
      tools = doc.value.is_object() && doc.value.contains("tools") ? doc.value["tools"] : doc.value;
    }
    model::Generator g(net, &tok, tools);
    gopt.constrained = constrained;
    const std::string text = raw ? prompt : "<|im_start|>user\n" + prompt + "<|im_end|>\n<|im_start|>assistant\n";
    const auto out = g.generate({tok.encode(text)}, gopt)[0];
    if (as_json) {
      std::cout << nlohmann::json{{"text", out.text}, {"tokens", out.tokens}, {"logprobs", out.logprobs},
                                  {"finish_reason", out.finish_reason}}
                       .dump()
                << "\n";
    } else {
      std::cout << out.text << "\n";
    }
  });
}

}  // namespace russ::app
