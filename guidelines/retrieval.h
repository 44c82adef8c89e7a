// GuidelineRetriever — Okapi BM25 (k1 = 1.2, b = 0.75) over each guideline's title, organ, side, keywords
// and step texts (title and keywords weighted up), with light stemming and stop words. The example
// queries are never indexed: they are the retrieval test set.
#pragma once

#include <map>
#include <string>
#include <vector>

#include "guidelines/guideline.h"

namespace russ {

struct RetrievalHit {
  const Guideline* guideline;
  double score;
};

class GuidelineRetriever {
 public:
  explicit GuidelineRetriever(const std::vector<const Guideline*>& guidelines);
  // Best first; at most `k` hits with a positive score.
  std::vector<RetrievalHit> search(const std::string& query, size_t k = 5) const;

  // Query/document analysis: lower-case words, stop words removed, plural 's' stripped.
  static std::vector<std::string> analyze(const std::string& text);

 private:
  struct Doc {
    const Guideline* g;
    std::map<std::string, double> tf;
    double length = 0;
  };
  std::vector<Doc> docs_;
  std::map<std::string, double> df_;
  double avg_len_ = 0;
};

// Top-1 accuracy of retrieval over every example query of the given guidelines.
struct RetrievalEval {
  size_t queries = 0, correct = 0;
  struct Miss {
    std::string query, expected, got;
  };
  std::vector<Miss> misses;
  double accuracy() const { return queries ? static_cast<double>(correct) / static_cast<double>(queries) : 0.0; }
};
RetrievalEval evaluate_retrieval(const std::vector<const Guideline*>& guidelines);

}  // namespace russ
