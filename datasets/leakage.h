// Leakage check — no long word n-gram of any held-out guideline's model-visible text (title, steps,
// queries) may appear in anything trained on: SFT traces, the tokenizer corpus, a pretraining corpus.
// Runs on every dataset build; a leaking build fails.
#pragma once

#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "guidelines/guideline.h"

namespace russ {

inline constexpr size_t kLeakageNgram = 8;

struct LeakageReport {
  size_t texts_checked = 0;
  struct Leak {
    std::string text_id;    // which trained text
    std::string guideline;  // which held-out guideline it quotes
    std::string ngram;
  };
  std::vector<Leak> leaks;  // at most one per trained text
  bool ok() const { return leaks.empty(); }
  nlohmann::json to_json() const;
};

// `trained`: (id, text) pairs of everything a model is trained on.
LeakageReport check_leakage(const std::vector<std::pair<std::string, std::string>>& trained,
                            const std::vector<const Guideline*>& heldout, size_t n = kLeakageNgram);

}  // namespace russ
