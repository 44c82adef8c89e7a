// Tests of the held-out leakage check: clean training text passes, a quoted held-out sentence fails.
#include <gtest/gtest.h>

#include "datasets/leakage.h"

using namespace russ;

namespace {
Guideline heldout() {
  Guideline g;
  g.id = "appendix_test";
  g.title = "Appendix survey in the right lower quadrant";
  GuidelineStep s;
  s.text = "Apply graded compression over the point of maximal tenderness and watch whether the tubular structure collapses.";
  g.steps.push_back(s);
  g.queries = {"look for appendicitis"};
  return g;
}
}  // namespace

TEST(Leakage, CleanTrainingTextPasses) {
  const Guideline h = heldout();
  const auto rep = check_leakage({{"train/0", "Scan along the planned trajectory at 10 mm/s with a contact force of 8 N."}}, {&h});
  EXPECT_TRUE(rep.ok());
  EXPECT_EQ(rep.texts_checked, 1u);
}

TEST(Leakage, QuotingAHeldOutStepFailsAndNamesTheSource) {
  const Guideline h = heldout();
  const auto rep = check_leakage(
      {{"train/0", "fine text"},
       {"train/1", "The model read: apply graded compression over the point of maximal tenderness and watch closely."}},
      {&h});
  ASSERT_FALSE(rep.ok());
  ASSERT_EQ(rep.leaks.size(), 1u);
  EXPECT_EQ(rep.leaks[0].text_id, "train/1");
  EXPECT_EQ(rep.leaks[0].guideline, "appendix_test");
  EXPECT_EQ(rep.to_json()["ok"], false);
}

TEST(Leakage, SevenSharedWordsAreNotALeak) {
  const Guideline h = heldout();
  // "apply graded compression over the point of" = 7 words, then diverges
  EXPECT_TRUE(check_leakage({{"t", "apply graded compression over the point of entry"}}, {&h}).ok());
}
