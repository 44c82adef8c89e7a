// Tokenizer: either a SentencePiece model trained in memory (protocol tags and chat markers as single tokens, byte
// fallback, digits split one per token so numbers are copied digit by digit) or loaded from any .model file, or
// a byte-level BPE (bpe_tokenizer.h: Qwen3, SmolLM2, Llama 3, GPT-2) loaded from a tokenizer.json or a .gguf.
// Also the per-token decoded text the constrained decoder matches against. Every method dispatches to the one
// it holds; the SentencePiece path is unchanged by the BPE one.
#pragma once

#include <memory>
#include <string>
#include <vector>

namespace russ::model {

class SpmBackend;
class BpeTokenizer;

// Tags the response protocol and the ChatML template use; each becomes one user-defined token.
const std::vector<std::string>& default_special_symbols();

struct TokenizerTrainOptions {
  int vocab_size = 4000;
  std::string model_type = "bpe";  // "bpe" or "unigram"
  std::vector<std::string> extra_symbols;  // appended to default_special_symbols()
  double character_coverage = 1.0;
  bool split_digits = true;
  int num_threads = 1;
};

class Tokenizer {
 public:
  Tokenizer();
  ~Tokenizer();
  Tokenizer(Tokenizer&&) noexcept;
  Tokenizer& operator=(Tokenizer&&) noexcept;

  // Trains on `corpus` (one sentence/document per entry) without touching the disk.
  static Tokenizer train(const std::vector<std::string>& corpus, const TokenizerTrainOptions& opt);
  // A tokenizer.model (SentencePiece), a tokenizer.json (byte-level BPE, with the tokenizer_config.json beside
  // it), a .gguf file (its tokenizer.ggml.* metadata), or a directory holding tokenizer.model or tokenizer.json
  // (tokenizer.model first: directories that ship both, e.g. Llama 2's, are SentencePiece models).
  static Tokenizer load(const std::string& path);
  // A serialised SentencePiece model, or a tokenizer.json's text (then without tokenizer_config.json's ids).
  static Tokenizer from_serialized(const std::string& bytes, const std::string& where);
  static Tokenizer from_bpe(BpeTokenizer bpe);
  // Writes serialized(): a SentencePiece model, or for BPE a tokenizer.json (file_name() says which).
  void save(const std::string& path) const;
  std::string serialized() const;
  const char* file_name() const;  // "tokenizer.model" or "tokenizer.json"
  bool is_bpe() const { return bpe_ != nullptr; }
  const BpeTokenizer* bpe() const { return bpe_.get(); }  // nullptr for SentencePiece

  // No special tokens (bos/eos) are added; added tokens in the text (<|im_end|>, <think>) are matched.
  std::vector<int> encode(const std::string& text) const;
  // add_special: bos/eos as the tokenizer's own configuration adds them (BPE: its post-processor or GGUF
  // add_bos_token; the SentencePiece models russ trains add none).
  std::vector<int> encode(const std::string& text, bool add_special) const;
  std::vector<std::string> encode_pieces(const std::string& text) const;
  std::string decode(const std::vector<int>& ids) const;

  int vocab_size() const;
  int piece_to_id(const std::string& piece) const;  // -1 when absent
  std::string id_to_piece(int id) const;
  int bos_id() const;
  int eos_id() const;
  int pad_id() const;
  int unk_id() const;
  // The bytes token `id` contributes when appended to decoded text ("▁" -> " ", "<0x41>" -> "A"; BPE: the
  // byte-level decoding, possibly part of a UTF-8 character, and an added token's content); empty for
  // SentencePiece control and unknown tokens and for ids outside the vocabulary (a model's padded rows).
  // decode(ids) == concatenation of token_text(id) for these models.
  const std::string& token_text(int id) const;
  // SentencePiece control tokens; BPE added tokens marked special (<|im_end|>, <|endoftext|>).
  bool is_control(int id) const;

 private:
  struct NoBackend {};
  explicit Tokenizer(NoBackend);
  void build_token_texts();
  std::unique_ptr<SpmBackend> sp_;
  std::unique_ptr<BpeTokenizer> bpe_;
  std::vector<std::string> texts_;
  std::string where_;
};

}  // namespace russ::model
