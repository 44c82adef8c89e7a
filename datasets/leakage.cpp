// Implementation of the held-out leakage check.
#include "datasets/leakage.h"

#include "guidelines/overlap.h"

namespace russ {

nlohmann::json LeakageReport::to_json() const {
  nlohmann::json l = nlohmann::json::array();
  for (const auto& x : leaks) l.push_back({{"text", x.text_id}, {"heldout_guideline", x.guideline}, {"ngram", x.ngram}});
  return {{"ok", ok()}, {"texts_checked", texts_checked}, {"ngram", kLeakageNgram}, {"leaks", l}};
}

LeakageReport check_leakage(const std::vector<std::pair<std::string, std::string>>& trained,
                            const std::vector<const Guideline*>& heldout, size_t n) {
  NgramIndex index(n);
  for (const Guideline* g : heldout)
    for (const auto& seg : g->visible_segments()) index.add(g->id, seg);
  LeakageReport rep;
  for (const auto& [id, text] : trained) {
    ++rep.texts_checked;
    const auto hits = index.find(text);
    if (!hits.empty()) rep.leaks.push_back({id, hits.front().source, hits.front().ngram});
  }
  return rep;
}

}  // namespace russ
