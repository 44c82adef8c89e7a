// Tests of BM25 guideline retrieval: ranking on the handbook, and the top-1 measurement over example queries.
#include <gtest/gtest.h>

#include "guidelines/handbook.h"
#include "guidelines/retrieval.h"

using namespace russ;

namespace {
const Handbook& handbook() {
  static const Handbook hb = Handbook::load(RUSS_DEFAULT_HANDBOOK);
  return hb;
}
}  // namespace

TEST(Retrieval, AnalyzerDropsStopWordsAndPlurals) {
  EXPECT_EQ(GuidelineRetriever::analyze("Please scan the kidneys"), (std::vector<std::string>{"scan", "kidney"}));
}

TEST(Retrieval, SideWordsSeparateLeftAndRightTargets) {
  if (!handbook().find("kidney_left_flank") || !handbook().find("kidney_right_flank")) GTEST_SKIP() << "needs both kidney guidelines";
  GuidelineRetriever r(handbook().split("all"));
  EXPECT_EQ(r.search("scan the left kidney", 1).at(0).guideline->id, "kidney_left_flank");
  EXPECT_EQ(r.search("scan the right kidney", 1).at(0).guideline->id, "kidney_right_flank");
}

TEST(Retrieval, UnrelatedQueryFindsNothing) {
  GuidelineRetriever r(handbook().split("all"));
  EXPECT_TRUE(r.search("zebra quantum", 3).empty());
}

TEST(Retrieval, ScoresAreSortedAndBounded) {
  GuidelineRetriever r(handbook().split("all"));
  const auto hits = r.search("kidney ultrasound", 3);
  ASSERT_FALSE(hits.empty());
  for (size_t i = 1; i < hits.size(); ++i) EXPECT_GE(hits[i - 1].score, hits[i].score);
  EXPECT_LE(hits.size(), 3u);
}

TEST(Retrieval, TopOneAccuracyOverExampleQueriesIsHigh) {
  const RetrievalEval ev = evaluate_retrieval(handbook().split("all"));
  ASSERT_GT(ev.queries, 0u);
  std::string misses;
  for (const auto& m : ev.misses) misses += "\n  " + m.query + " -> " + m.got + " (expected " + m.expected + ")";
  EXPECT_GE(ev.accuracy(), 0.9) << misses;
}
