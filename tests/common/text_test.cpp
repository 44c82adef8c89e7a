// Tests for russ::text helpers: splitting, words, edit distance suggestions, number formatting.
#include <gtest/gtest.h>

#include "common/text.h"

using namespace russ;

TEST(Text, WordsLowercaseAndSplitOnPunctuation) {
  EXPECT_EQ(text::words("T12-L5 level, Right_Side!"), (std::vector<std::string>{"t12", "l5", "level", "right", "side"}));
}

TEST(Text, DidYouMeanSuggestsCloseCandidateOnly) {
  EXPECT_EQ(text::closest("plan_trajectroy", {"plan_trajectory", "finish"}), "plan_trajectory");
  EXPECT_EQ(text::closest("zzzz", {"plan_trajectory", "finish"}), "");
}

TEST(Text, FmtNumDropsFractionForIntegers) {
  EXPECT_EQ(text::fmt_num(10.0), "10");
  EXPECT_EQ(text::fmt_num(0.55), "0.55");
  EXPECT_EQ(text::fmt_num(-3.0), "-3");
}

TEST(Text, SquashSpacesCollapsesRuns) { EXPECT_EQ(text::squash_spaces("  a \n b\t\tc "), "a b c"); }

TEST(Text, IdentifiersAndNumbersAreStatedOnlyAsWholeWords) {
  EXPECT_TRUE(text::names_identifier("Sweep over the Portal Vein", "portal_vein"));
  EXPECT_TRUE(text::names_identifier("the navel (umbilicus)", "umbilicus"));
  EXPECT_FALSE(text::names_identifier("from right_12th_rib_tip", "right"));
  EXPECT_FALSE(text::names_identifier("the leftover", "left"));
  EXPECT_TRUE(text::states_number("at 2.5 n", 2.5));
  EXPECT_FALSE(text::states_number("at 2.5 n", 5));
  EXPECT_FALSE(text::states_number("level l5", 5));
  EXPECT_TRUE(text::states_number("up to 15 n.", 15));
}
