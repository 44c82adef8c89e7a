// Long word n-gram overlap between texts — the hygiene check that keeps held-out guideline content out of
// everything trained on (the handbook validator here; the dataset leakage check later).
#pragma once

#include <map>
#include <set>
#include <string>
#include <vector>

namespace russ {

// Lower-cased word n-grams ("a b c ...") of a text.
std::set<std::string> word_ngrams(const std::string& text, size_t n);

class NgramIndex {
 public:
  explicit NgramIndex(size_t n) : n_(n) {}
  // Adds a text under a source name ("train/kidney_right.yaml").
  void add(const std::string& source, const std::string& text);
  struct Hit {
    std::string ngram;
    std::string source;
  };
  // Every n-gram of `text` that one of the added sources also contains (one hit per n-gram).
  std::vector<Hit> find(const std::string& text) const;
  size_t n() const { return n_; }

 private:
  size_t n_;
  std::map<std::string, std::string> grams_;  // n-gram -> first source
};

}  // namespace russ
