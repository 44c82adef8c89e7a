// bench_bpe_tokenizer: byte-level BPE encoding throughput on one thread, the figure docs/performance.md compares with
// Hugging Face `tokenizers` (RAYON_NUM_THREADS=1 encode_batch over the same texts; docs/notes/issue-19-bpe.md).
//   bench_bpe_tokenizer --model PATH [--corpus FILE] [--repeat N]
// PATH: a tokenizer.json, a .gguf or a directory (Tokenizer::load). FILE: .jsonl ("text" of every line; default
// tests/data/tokenizer/parity.jsonl) or any text file (one text per line). The first pass starts with an empty
// word cache; later passes reuse it, as `tokenizers` reuses its own. Prints one JSON line.
#include <chrono>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "bench/bench_clock.h"
#include "model/tokenizer.h"

namespace {

std::vector<std::string> read_corpus(const std::string& path) {
  std::vector<std::string> texts;
  std::ifstream in(path);
  const bool jsonl = path.size() > 6 && path.compare(path.size() - 6, 6, ".jsonl") == 0;
  for (std::string line; std::getline(in, line);)
    texts.push_back(jsonl ? nlohmann::json::parse(line)["text"].get<std::string>() : line);
  return texts;
}

}  // namespace

int main(int argc, char** argv) {
  std::string model, corpus = std::string(RUSS_SOURCE_DIR) + "/tests/data/tokenizer/parity.jsonl";
  int repeat = 5;
  for (int i = 1; i + 1 < argc; i += 2) {
    if (!std::strcmp(argv[i], "--model")) model = argv[i + 1];
    else if (!std::strcmp(argv[i], "--corpus")) corpus = argv[i + 1];
    else if (!std::strcmp(argv[i], "--repeat")) repeat = std::stoi(argv[i + 1]);
  }
  if (model.empty()) {
    std::fprintf(stderr, "usage: bench_bpe_tokenizer --model PATH [--corpus FILE] [--repeat N]\n");
    return 2;
  }
  const std::vector<std::string> texts = read_corpus(corpus);
  size_t bytes = 0;
  for (const auto& t : texts) bytes += t.size();

  double t0 = russ::bench::thread_cpu_ms();
  const auto tok = russ::model::Tokenizer::load(model);
  const double load_ms = russ::bench::thread_cpu_ms() - t0;

  auto pass = [&](size_t* tokens) {
    const double start = russ::bench::thread_cpu_ms();
    size_t n = 0;
    for (const auto& t : texts) n += tok.encode(t).size();
    *tokens = n;
    return russ::bench::thread_cpu_ms() - start;
  };
  size_t tokens = 0;
  const double cold_ms = pass(&tokens);
  double warm_ms = 1e300;
  for (int r = 0; r < repeat; ++r) warm_ms = std::min(warm_ms, pass(&tokens));

  const nlohmann::json out = {{"model", model},
                              {"corpus", corpus},
                              {"texts", texts.size()},
                              {"bytes", bytes},
                              {"tokens", tokens},
                              {"load_cpu_ms", load_ms},
                              {"cold_pass_cpu_ms", cold_ms},
                              {"warm_pass_cpu_ms", warm_ms},
                              {"warm_mb_per_s", bytes / 1e6 / (warm_ms / 1e3)},
                              {"warm_tokens_per_s", tokens / (warm_ms / 1e3)},
                              {"load_average", russ::bench::load_average()}};
  std::printf("%s\n", out.dump().c_str());
}
