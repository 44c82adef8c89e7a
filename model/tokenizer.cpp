// SentencePiece training (in memory) and encoding/decoding with russ::Error on failure, through the isolated
// libruss_spm.so module (spm_backend.h explains the protobuf clash that makes it a module); byte-level BPE
// through BpeTokenizer. Which one a path holds is decided here (load()).
#include "model/tokenizer.h"

#include <dlfcn.h>
#include <unistd.h>

#include <cstdlib>
#include <cstring>
#include <fstream>
#include <mutex>
#include <sstream>

#include "common/error.h"
#include "common/files.h"
#include "common/text.h"
#include "model/bpe_tokenizer.h"
#include "model/gguf.h"
#include "model/spm_backend.h"

namespace russ::model {
namespace {

using BackendFactory = SpmBackend* (*)();

// Finds and loads libruss_spm.so once: $RUSS_SPM_MODULE, the build-time path, then next to the executable.
BackendFactory backend_factory() {
  static BackendFactory factory = nullptr;
  static std::once_flag once;
  static std::string error;
  std::call_once(once, [] {
    std::vector<std::string> candidates;
    if (const char* env = std::getenv("RUSS_SPM_MODULE"); env && *env) candidates.push_back(env);
    candidates.push_back(RUSS_SPM_MODULE_PATH);
    char exe[4096];
    const ssize_t n = ::readlink("/proc/self/exe", exe, sizeof(exe) - 1);
    if (n > 0) {
      std::string dir(exe, n);
      dir = dir.substr(0, dir.rfind('/'));
      candidates.push_back(dir + "/libruss_spm.so");
      candidates.push_back(dir + "/../lib/libruss_spm.so");
    }
    for (const auto& path : candidates) {
      void* handle = ::dlopen(path.c_str(), RTLD_NOW | RTLD_LOCAL | RTLD_DEEPBIND);
      if (!handle) {
        error += std::string("\n  ") + ::dlerror();
        continue;
      }
      factory = reinterpret_cast<BackendFactory>(::dlsym(handle, "russ_spm_backend_new"));
      if (factory) return;
      error += "\n  " + path + ": no russ_spm_backend_new";
    }
  });
  if (!factory)
    fail(Location{"libruss_spm.so"}, "cannot load the SentencePiece module:" + error,
         "build the russ_spm target or set RUSS_SPM_MODULE to its path");
  return factory;
}

std::string join_symbols(const std::vector<std::string>& syms) {
  std::string out;
  for (const auto& s : syms) {
    if (s.find(',') != std::string::npos || s.find(' ') != std::string::npos)
      fail(Location{"<tokenizer training>"}, "special symbol '" + s + "' contains a comma or a space",
           "SentencePiece takes symbols as a comma-separated list");
    if (!out.empty()) out += ",";
    out += s;
  }
  return out;
}


// A tokenizer.json rather than a SentencePiece protobuf: JSON text opens with '{'.
bool looks_like_json(const std::string& bytes) {
  for (char c : bytes) {
    if (c == ' ' || c == '\n' || c == '\r' || c == '\t') continue;
    return c == '{';
  }
  return false;
}

const std::string& empty_text() {
  static const std::string none;
  return none;
}

}  // namespace

const std::vector<std::string>& default_special_symbols() {
  static const std::vector<std::string> syms = {
      "<|im_start|>", "<|im_end|>", "<|endoftext|>", "<think>",  "</think>", "<tool>", "</tool>",
      "<tools>",      "</tools>",   "<tool_response>", "</tool_response>", "<obs>", "</obs>"};
  return syms;
}

Tokenizer::Tokenizer() : sp_(backend_factory()()) {}
Tokenizer::Tokenizer(NoBackend) {}
Tokenizer::~Tokenizer() = default;
Tokenizer::Tokenizer(Tokenizer&&) noexcept = default;
Tokenizer& Tokenizer::operator=(Tokenizer&&) noexcept = default;

Tokenizer Tokenizer::train(const std::vector<std::string>& corpus, const TokenizerTrainOptions& opt) {
  if (corpus.empty()) fail(Location{"<tokenizer training>"}, "tokenizer training corpus is empty", "give it some text");
  std::vector<std::string> syms = default_special_symbols();
  syms.insert(syms.end(), opt.extra_symbols.begin(), opt.extra_symbols.end());
  std::ostringstream args;
  // Identity normalisation, no dummy prefix and kept whitespace make decode(encode(x)) == x byte for byte.
  args << "--model_type=" << opt.model_type << " --vocab_size=" << opt.vocab_size
       << " --character_coverage=" << opt.character_coverage << " --byte_fallback=true"
       << " --split_digits=" << (opt.split_digits ? "true" : "false")
       << " --normalization_rule_name=identity --add_dummy_prefix=false --remove_extra_whitespaces=false"
       << " --allow_whitespace_only_pieces=true --hard_vocab_limit=false"
       << " --unk_id=0 --bos_id=1 --eos_id=2 --pad_id=3"
       << " --max_sentence_length=65536 --num_threads=" << opt.num_threads << " --minloglevel=2"
       << " --user_defined_symbols=" << join_symbols(syms);
  Tokenizer t;
  std::string proto, err;
  if (!t.sp_->train(args.str(), corpus, &proto, &err))
    fail(Location{"<tokenizer training>"}, "SentencePiece training failed: " + err,
         "a larger corpus or a smaller --vocab-size usually fixes this");
  return from_serialized(proto, "<trained tokenizer>");
}

Tokenizer Tokenizer::from_bpe(BpeTokenizer bpe) {
  Tokenizer t{NoBackend{}};
  t.bpe_ = std::make_unique<BpeTokenizer>(std::move(bpe));
  t.where_ = t.bpe_->spec().where;
  return t;
}

Tokenizer Tokenizer::from_serialized(const std::string& bytes, const std::string& where) {
  if (looks_like_json(bytes)) return from_bpe(bpe_from_tokenizer_json(bytes, where));
  Tokenizer t;
  std::string err;
  if (!t.sp_->load(bytes, &err))
    fail(Location{where}, "not a SentencePiece model: " + err,
         "pass a tokenizer.model written by SentencePiece or `russ tokenizer train`");
  t.where_ = where;
  t.build_token_texts();
  return t;
}

Tokenizer Tokenizer::load(const std::string& path) {
  if (is_directory(path)) {
    for (const char* name : {"tokenizer.model", "tokenizer.json"})
      if (file_exists(path + "/" + name)) return load(path + "/" + name);
    fail(Location{path}, "the directory holds neither tokenizer.model nor tokenizer.json",
         "give a tokenizer file, a .gguf, or a model directory that ships its tokenizer");
  }
  if (is_gguf_path(path)) return from_bpe(bpe_from_gguf(GgufFile::open(path)));
  if (text::ends_with(path, ".json")) return from_bpe(load_bpe_tokenizer_json(path));
  const std::string bytes = read_file(path);
  if (looks_like_json(bytes)) return from_bpe(load_bpe_tokenizer_json(path));
  return from_serialized(bytes, path);
}

void Tokenizer::save(const std::string& path) const { write_file_atomic(path, serialized()); }

std::string Tokenizer::serialized() const { return bpe_ ? bpe_->to_tokenizer_json() : sp_->serialized(); }

const char* Tokenizer::file_name() const { return bpe_ ? "tokenizer.json" : "tokenizer.model"; }

void Tokenizer::build_token_texts() {
  const int n = sp_->piece_size();
  texts_.assign(n, "");
  for (int i = 0; i < n; ++i) {
    if (sp_->is_control(i) || sp_->is_unknown(i) || sp_->is_unused(i)) continue;
    const std::string piece = sp_->id_to_piece(i);
    if (sp_->is_byte(i)) {  // "<0xAB>"
      texts_[i] = std::string(1, static_cast<char>(std::stoi(piece.substr(3, 2), nullptr, 16)));
      continue;
    }
    std::string text;
    for (size_t p = 0; p < piece.size();) {
      if (piece.compare(p, 3, "\xE2\x96\x81") == 0) {  // U+2581 LOWER ONE EIGHTH BLOCK stands for a space
        text += ' ';
        p += 3;
      } else {
        text += piece[p++];
      }
    }
    texts_[i] = text;
  }
}

std::vector<int> Tokenizer::encode(const std::string& text, bool add_special) const {
  if (bpe_) return bpe_->encode(text, add_special);
  return encode(text);
}

std::vector<int> Tokenizer::encode(const std::string& text) const {
  if (bpe_) return bpe_->encode(text);
  std::vector<int> ids;
  std::string err;
  if (!sp_->encode(text, &ids, &err)) fail(Location{where_}, "encoding failed: " + err);
  return ids;
}

std::vector<std::string> Tokenizer::encode_pieces(const std::string& text) const {
  if (bpe_) return bpe_->encode_pieces(text);
  std::vector<std::string> pieces;
  std::string err;
  if (!sp_->encode_pieces(text, &pieces, &err)) fail(Location{where_}, "encoding failed: " + err);
  return pieces;
}

std::string Tokenizer::decode(const std::vector<int>& ids) const {
  if (bpe_) return bpe_->decode(ids);
  for (int id : ids)
    if (id < 0 || id >= vocab_size())
      fail(Location{where_}, "token id " + std::to_string(id) + " is outside the vocabulary (size " +
                                 std::to_string(vocab_size()) + ")");
  std::string out, err;
  if (!sp_->decode(ids, &out, &err)) fail(Location{where_}, "decoding failed: " + err);
  return out;
}

int Tokenizer::vocab_size() const { return bpe_ ? bpe_->vocab_size() : sp_->piece_size(); }
int Tokenizer::piece_to_id(const std::string& piece) const {
  if (bpe_) return bpe_->piece_to_id(piece);
  const int id = sp_->piece_to_id(piece);
  return (id == sp_->unk_id() && piece != sp_->id_to_piece(id)) ? -1 : id;
}
std::string Tokenizer::id_to_piece(int id) const { return bpe_ ? bpe_->id_to_piece(id) : sp_->id_to_piece(id); }
int Tokenizer::bos_id() const { return bpe_ ? bpe_->bos_id() : sp_->bos_id(); }
int Tokenizer::eos_id() const { return bpe_ ? bpe_->eos_id() : sp_->eos_id(); }
int Tokenizer::pad_id() const { return bpe_ ? bpe_->pad_id() : sp_->pad_id(); }
int Tokenizer::unk_id() const { return bpe_ ? bpe_->unk_id() : sp_->unk_id(); }
const std::string& Tokenizer::token_text(int id) const {
  if (bpe_) return bpe_->token_bytes(id);
  return id >= 0 && id < static_cast<int>(texts_.size()) ? texts_[id] : empty_text();
}
bool Tokenizer::is_control(int id) const { return bpe_ ? bpe_->is_special(id) : sp_->is_control(id); }

}  // namespace russ::model
