// Word n-gram extraction and the overlap index.
#include "guidelines/overlap.h"

#include "common/text.h"

namespace russ {

std::set<std::string> word_ngrams(const std::string& s, size_t n) {
  const auto w = text::words(s);
  std::set<std::string> out;
  for (size_t i = 0; i + n <= w.size(); ++i) {
    std::string g = w[i];
    for (size_t j = 1; j < n; ++j) g += " " + w[i + j];
    out.insert(g);
  }
  return out;
}

void NgramIndex::add(const std::string& source, const std::string& text) {
  for (const auto& g : word_ngrams(text, n_)) grams_.emplace(g, source);
}

std::vector<NgramIndex::Hit> NgramIndex::find(const std::string& text) const {
  std::vector<Hit> hits;
  for (const auto& g : word_ngrams(text, n_)) {
    auto it = grams_.find(g);
    if (it != grams_.end()) hits.push_back({g, it->second});
  }
  return hits;
}

}  // namespace russ
