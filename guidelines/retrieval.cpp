// BM25 retrieval over guidelines and its top-1 evaluation on the example queries.
#include "guidelines/retrieval.h"

#include <algorithm>
#include <cmath>
#include <set>

#include "common/text.h"

namespace russ {

namespace {

const std::set<std::string> kStop = {"a", "an", "the", "of", "to", "and", "or", "in", "on", "at", "for", "with",
                                     "by", "from", "is", "are", "be", "it", "this", "that", "please", "me", "my",
                                     "i", "we", "you", "can", "could", "would", "need", "want", "do", "an", "s",
                                     "then", "if", "as", "into", "onto", "its", "their", "them"};

std::string stem(const std::string& w) {
  if (w.size() > 4 && text::ends_with(w, "ies")) return w.substr(0, w.size() - 3) + "y";
  if (w.size() > 3 && text::ends_with(w, "s") && !text::ends_with(w, "ss") && !text::ends_with(w, "us"))
    return w.substr(0, w.size() - 1);
  return w;
}

constexpr double kK1 = 1.2, kB = 0.75;

}  // namespace

std::vector<std::string> GuidelineRetriever::analyze(const std::string& s) {
  std::vector<std::string> out;
  for (const auto& w : text::words(s)) {
    if (kStop.count(w)) continue;
    out.push_back(stem(w));
  }
  return out;
}

GuidelineRetriever::GuidelineRetriever(const std::vector<const Guideline*>& guidelines) {
  for (const Guideline* g : guidelines) {
    Doc d;
    d.g = g;
    auto add = [&](const std::string& text, double weight) {
      for (const auto& t : analyze(text)) {
        d.tf[t] += weight;
        d.length += weight;
      }
    };
    add(g->title, 3.0);
    add(g->organ, 3.0);
    add(g->side, 2.0);
    for (const auto& k : g->keywords) add(k, 2.0);
    for (const auto& st : g->steps) add(st.text, 1.0);
    for (const auto& kv : d.tf) df_[kv.first] += 1.0;
    docs_.push_back(std::move(d));
  }
  double total = 0;
  for (const auto& d : docs_) total += d.length;
  avg_len_ = docs_.empty() ? 1.0 : total / static_cast<double>(docs_.size());
}

std::vector<RetrievalHit> GuidelineRetriever::search(const std::string& query, size_t k) const {
  const auto terms = analyze(query);
  const double n = static_cast<double>(docs_.size());
  std::vector<RetrievalHit> hits;
  for (const auto& d : docs_) {
    double score = 0;
    for (const auto& t : terms) {
      auto tf = d.tf.find(t);
      if (tf == d.tf.end()) continue;
      const double df = df_.at(t);
      const double idf = std::log(1.0 + (n - df + 0.5) / (df + 0.5));
      score += idf * tf->second * (kK1 + 1) / (tf->second + kK1 * (1 - kB + kB * d.length / avg_len_));
    }
    if (score > 0) hits.push_back({d.g, score});
  }
  std::stable_sort(hits.begin(), hits.end(), [](const RetrievalHit& a, const RetrievalHit& b) { return a.score > b.score; });
  if (hits.size() > k) hits.resize(k);
  return hits;
}

RetrievalEval evaluate_retrieval(const std::vector<const Guideline*>& guidelines) {
  GuidelineRetriever r(guidelines);
  RetrievalEval ev;
  for (const Guideline* g : guidelines) {
    for (const auto& q : g->queries) {
      ++ev.queries;
      const auto hits = r.search(q, 1);
      const std::string got = hits.empty() ? "" : hits.front().guideline->id;
      if (got == g->id) ++ev.correct;
      else ev.misses.push_back({q, g->id, got});
    }
  }
  return ev;
}

}  // namespace russ
