// libFuzzer harness: the tokenizer.json reader (model/bpe_tokenizer.h bpe_from_tokenizer_json) on any bytes, then
// the tokenizer it built on fixed texts and on the input's own tail: encode (with and without special tokens),
// pieces, decode. Refusals must be russ::Error; any other exception, a crash or a hang is a finding. Decoding what
// was encoded from valid UTF-8 must give the text back unless the tokenizer normalises (checked loosely: no crash).
#include <cstdint>
#include <string>

#include "common/error.h"
#include "model/bpe_tokenizer.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const russ::model::BpeTokenizer tok = russ::model::bpe_from_tokenizer_json(text, "fuzz/tokenizer.json");
    const std::string tail = text.substr(text.size() > 256 ? text.size() - 256 : 0);
    for (const std::string& s : {std::string("Scan the right kidney at 15 mm/s."), std::string("<|im_start|>user\n\xc3\xa9 \xf0\x9f\x98\x80\n"), tail}) {
      (void)tok.decode(tok.encode(s, false));
      (void)tok.decode(tok.encode(s, true));
      (void)tok.encode_pieces(s);
    }
    (void)tok.token_bytes(tok.vocab_size() - 1);
    (void)tok.token_bytes(-1);
  } catch (const russ::Error&) {
  }
  return 0;
}
