// Tokenizer: a SentencePiece model trained in memory (protocol tags and chat markers as single tokens, byte
// fallback, digits split one per token so numbers are copied digit by digit) or loaded from any .model file.
// Also the per-token decoded text the constrained decoder matches against. Does not implement Qwen3's
// byte-level BPE (see docs/notes/issue-4.md).
#pragma once

#include <memory>
#include <string>
#include <vector>

namespace russ::model {

class SpmBackend;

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
  static Tokenizer load(const std::string& path);
  static Tokenizer from_serialized(const std::string& bytes, const std::string& where);
  void save(const std::string& path) const;
  std::string serialized() const;

  std::vector<int> encode(const std::string& text) const;
  std::vector<std::string> encode_pieces(const std::string& text) const;
  std::string decode(const std::vector<int>& ids) const;

  int vocab_size() const;
  int piece_to_id(const std::string& piece) const;  // -1 when absent
  std::string id_to_piece(int id) const;
  int bos_id() const;
  int eos_id() const;
  int pad_id() const;
  int unk_id() const;
  // The bytes token `id` contributes when appended to decoded text ("▁" -> " ", "<0x41>" -> "A"); empty for
  // control and unknown tokens. decode(ids) == concatenation of token_text(id) for these models.
  const std::string& token_text(int id) const;
  bool is_control(int id) const;

 private:
  void build_token_texts();
  std::unique_ptr<SpmBackend> sp_;
  std::vector<std::string> texts_;
  std::string where_;
};

}  // namespace russ::model
