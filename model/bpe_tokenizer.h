// BpeTokenizer: byte-level BPE (GPT-2, Llama 3, Qwen2/Qwen3, SmolLM2) encoding exactly as Hugging Face
// `tokenizers` does — added tokens matched first (leftmost-longest, lstrip/rstrip/single_word), NFC, the
// pre-tokenizer's Split regexes (PCRE2, JIT, match limits), Digits, ByteLevel, then the rank-ordered merges — and
// decoding back to bytes. Built from a plain BpeSpec, which the loaders fill from a tokenizer.json (+ the
// tokenizer_config.json beside it) or from GGUF metadata (tokenizer.ggml.*, pre-tokenizer from llama.cpp's table).
// Torch-free. Scope: byte-level BPE only — a tokenizer.json with another model (WordPiece, Unigram, WordLevel), a
// Metaspace pre-tokenizer or BPE dropout is refused by the loader naming the field; its top-level truncation /
// padding settings are not applied (callers cut and pad sequences themselves); encode returns ids, no offsets.
//
// Input that is not valid UTF-8 (which `tokenizers` cannot be given: Rust takes &str) is encoded, never refused:
// added tokens are still matched on the raw bytes, every maximal run of invalid bytes becomes a word of its own
// (no normalisation, no regex) and is merged like any other byte sequence, so decode(encode(x)) == x for every
// byte string x that NFC leaves alone, when the vocabulary holds all 256 bytes (Qwen3's does; SmolLM2's lacks 21,
// e.g. 0x04 and 0xF5–0xFF, which are dropped, as `tokenizers` drops a character it has no token for). decode()
// returns the raw bytes (a token may end inside a UTF-8 character); `tokenizers` would write U+FFFD there.
#pragma once

#include <memory>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace russ::model {

class GgufFile;

// How a Split step treats the matches (tokenizer.json's SplitDelimiterBehavior).
enum class SplitBehavior { Removed, Isolated, MergedWithPrevious, MergedWithNext, Contiguous };

// One pre-tokenizer step; the steps run in order, each on every piece the previous ones produced.
struct BpePreTokenizer {
  enum class Kind { Split, Digits, ByteLevel };
  Kind kind = Kind::ByteLevel;
  // Split: a regex in tokenizer.json's (Oniguruma) syntax, or a literal string.
  std::string pattern;
  bool pattern_is_regex = true;
  SplitBehavior behavior = SplitBehavior::Isolated;
  bool invert = false;
  // Digits: every numeric character alone (true) or runs of them together (false).
  bool individual_digits = false;
  // ByteLevel (must be the last step): a space before pieces that lack one, then GPT-2's split pattern.
  bool add_prefix_space = false;
  bool use_regex = true;
  bool trim_offsets = true;  // offsets are not computed; kept so a written tokenizer.json says what it read
};

struct BpeAddedToken {
  int id = -1;
  std::string content;
  bool special = false;      // a control token: is_special(), skipped by nothing here (decode keeps it)
  bool lstrip = false;       // swallows the whitespace on its left
  bool rstrip = false;       // ... on its right
  bool normalized = false;   // matched in the normalised text instead of the raw text
  bool single_word = false;  // matched only with no word character touching either end
};

struct BpeSpec {
  std::vector<std::string> vocab;  // id -> token in GPT-2's byte-to-unicode form ("Ġthe"); ids 0..N-1
  std::vector<std::pair<std::string, std::string>> merges;  // in rank order
  std::vector<BpeAddedToken> added;  // ids either in the vocab (same content) or N, N+1, ...
  bool nfc = false;                  // the NFC normaliser
  std::vector<BpePreTokenizer> pre;  // ends with a ByteLevel step
  bool ignore_merges = false;        // a word that is a vocab entry is one token (Llama 3)
  bool byte_fallback = false;        // unknown characters as <0xNN> tokens
  bool fuse_unk = false;
  std::string unk_token;             // the model's unknown token ("" = none: unknown characters are dropped)
  int bos_id = -1, eos_id = -1, pad_id = -1, unk_id = -1;
  bool add_bos = false, add_eos = false;  // what encode(text, add_special=true) adds
  std::string where;                      // names the source in errors
};

class BpeTokenizer {
 public:
  // Validates the spec (merges name vocab entries, ids unique and in range, regexes compile) and builds the
  // tables; a russ::Error names spec.where and the offending entry.
  explicit BpeTokenizer(BpeSpec spec);
  ~BpeTokenizer();
  BpeTokenizer(BpeTokenizer&&) noexcept;
  BpeTokenizer& operator=(BpeTokenizer&&) noexcept;

  // Token ids of `text` (any bytes). add_special: bos/eos around it as spec.add_bos / add_eos say. Thread-safe.
  std::vector<int> encode(std::string_view text, bool add_special = false) const;
  // The same tokens as strings (byte-level form; added tokens as their content).
  std::vector<std::string> encode_pieces(std::string_view text) const;
  // The bytes of `ids` (each checked to be in range): the concatenation of token_bytes(id).
  std::string decode(const std::vector<int>& ids) const;

  int vocab_size() const;                               // one past the largest id
  int piece_to_id(const std::string& piece) const;      // added content or vocab string; -1 when absent
  const std::string& id_to_piece(int id) const;         // "" out of range
  const std::string& token_bytes(int id) const;         // what the token adds to decoded text; "" out of range
  bool is_special(int id) const;                        // an added token marked special
  bool is_added(int id) const;
  int bos_id() const;
  int eos_id() const;
  int pad_id() const;
  int unk_id() const;
  const BpeSpec& spec() const;

  // A tokenizer.json that `tokenizers` and bpe_from_tokenizer_json() load back to this tokenizer (bos/eos ids are
  // tokenizer_config.json's business: see tokenizer_config_json()).
  std::string to_tokenizer_json() const;
  // The special-token half of a tokenizer_config.json: bos/eos/pad/unk tokens, add_bos/add_eos, added tokens.
  std::string tokenizer_config_json() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// From a tokenizer.json's text (`where` names it in errors) and, when not empty, the tokenizer_config.json beside
// it (bos/eos/pad/unk tokens, add_bos_token/add_eos_token). The JSON is depth-checked before it is parsed.
BpeTokenizer bpe_from_tokenizer_json(const std::string& json_text, const std::string& where,
                                     const std::string& config_text = "", const std::string& config_where = "");
// Reads `path` (a tokenizer.json) and the tokenizer_config.json in its directory when there is one.
BpeTokenizer load_bpe_tokenizer_json(const std::string& path);
// From a GGUF's tokenizer.ggml.* metadata (model "gpt2"): tokens, token types (control and user-defined tokens are
// added tokens), merges, special ids, add_bos/add_eos, and tokenizer.ggml.pre mapped to llama.cpp's regexes.
BpeTokenizer bpe_from_gguf(const GgufFile& gguf);

// What a tokenizer.ggml.pre name stands for: llama.cpp's split regexes (then ByteLevel), and what the model's
// Hugging Face tokenizer does besides (qwen2: NFC; llama3: ignore_merges and a bos by default).
struct GgufPreTokenizer {
  std::vector<BpePreTokenizer> steps;
  bool nfc = false;
  bool ignore_merges = false;
  bool add_bos = false;  // llama.cpp's default when tokenizer.ggml.add_bos_token is absent
};
// smollm (+ starcoder, refact, command-r, codeshell, exaone), qwen2 (+ deepseek-r1-qwen, stablelm2), llama3 /
// llama-v3 / llama-bpe / falcon3, gpt-2 / gpt2 (+ phi-2, mpt, olmo, jais), default; throws naming `where` for others.
GgufPreTokenizer gguf_pre_tokenizer(const std::string& pre, const std::string& where);

}  // namespace russ::model
