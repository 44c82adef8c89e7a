// libFuzzer harness: the GGUF reader (model/gguf.h) on any bytes — header, metadata of every type, tensor infos,
// alignment — then dequantisation of its small tensors and, when the metadata holds one, the byte-level BPE
// tokenizer built from it (encode / decode). Refusals must be russ::Error; any other exception, a crash, a hang or
// an allocation far beyond the input's size is a finding.
#include <cstdint>
#include <string>

#include "common/error.h"
#include "model/bpe_tokenizer.h"
#include "model/gguf.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  try {
    const russ::model::GgufFile f = russ::model::GgufFile::parse(reinterpret_cast<const char*>(data), size, "fuzz.gguf");
    for (const auto& t : f.tensors())
      if (t.elements() <= (int64_t(1) << 16)) (void)f.dequantize(t);
    if (f.has("tokenizer.ggml.model")) {
      const russ::model::BpeTokenizer tok = russ::model::bpe_from_gguf(f);
      for (const char* text : {"Scan the right kidney.", "<think>x</think><tool>{\"name\": \"finish\"}</tool>", "\xff\xfe"}) {
        const std::vector<int> ids = tok.encode(text, true);
        (void)tok.decode(ids);
      }
    }
  } catch (const russ::Error&) {
  }
  return 0;
}
