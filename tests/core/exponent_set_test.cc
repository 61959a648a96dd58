#include "orthocal/core/exponent_set.h"

#include <random>
#include <set>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "test_support.h"

namespace orthocal {
namespace {

using ::orthocal::testing::ErrorOf;
using ::testing::HasSubstr;

TEST(ExponentSet, TensorFollowsRuleThree) {
  // The paper's (19): s = (2, 2, 1), 18 terms, and i' = 16 is (1, 2, 1).
  const ExponentSet s = ExponentSet::Tensor({2, 2, 1});
  ASSERT_EQ(s.size(), 18);
  EXPECT_EQ(s.term(16), (MultiIndex{1, 2, 1}));
  EXPECT_EQ(s.term(1), (MultiIndex{1, 0, 0}));
  for (int i = 0; i < s.size(); ++i) {
    const MultiIndex m = s.term(i);
    // (3) written out: i = i1 + 3·i2 + 9·i3.
    EXPECT_EQ(m[0] + 3 * m[1] + 9 * m[2], i);
  }
  EXPECT_TRUE(s.is_tensor());
}

TEST(ExponentSet, RuleThreeRoundTripsOnRandomDegrees) {
  std::mt19937 rng(3);
  for (int trial = 0; trial < 200; ++trial) {
    const int dims = 1 + static_cast<int>(rng() % 4);
    std::vector<int> s(dims);
    int terms = 1;
    for (int& d : s) {
      d = static_cast<int>(rng() % 6);
      terms *= d + 1;
    }
    for (int i = 0; i < terms; ++i) {
      const MultiIndex m = ExponentSet::TensorMultiIndex(i, s);
      for (int j = 0; j < dims; ++j) {
        ASSERT_GE(m[j], 0);
        ASSERT_LE(m[j], s[j]);
      }
      ASSERT_EQ(ExponentSet::TensorFlatIndex(m, s), i);
    }
  }
}

TEST(ExponentSet, TotalDegreeHasTheRightMembers) {
  const ExponentSet s = ExponentSet::TotalDegree(3, 4);
  // C(4 + 3, 3) monomials of total degree ≤ 4 in three variables.
  EXPECT_EQ(s.size(), 35);
  for (int i = 0; i < s.size(); ++i) {
    const MultiIndex m = s.term(i);
    EXPECT_LE(m[0] + m[1] + m[2], 4);
  }
  EXPECT_FALSE(s.is_tensor());
  const ExponentSet capped = ExponentSet::TotalDegree({6, 6, 1}, 6);
  EXPECT_EQ(capped.max_degrees(), (std::vector<int>{6, 6, 1}));
  EXPECT_TRUE(capped.Find({3, 3, 0}).has_value());
  EXPECT_FALSE(capped.Find({3, 3, 1}).has_value());
}

TEST(ExponentSet, EveryTermComesAfterItsDivisors) {
  const ExponentSet s = ExponentSet::TotalDegree({5, 4, 2}, 6);
  for (int i = 0; i < s.size(); ++i) {
    for (int j = 0; j < 3; ++j) {
      MultiIndex lower = s.term(i);
      if (lower[j] == 0) continue;
      --lower[j];
      const auto at = s.Find(lower);
      ASSERT_TRUE(at.has_value());
      EXPECT_LT(*at, i);
    }
  }
}

TEST(ExponentSet, DownwardClosedSortsAndFinds) {
  const ExponentSet s = ExponentSet::DownwardClosed(2, {{0, 1}, {2, 0}, {0, 0}, {1, 0}, {1, 1}});
  EXPECT_EQ(s.size(), 5);
  EXPECT_EQ(s.term(0), (MultiIndex{0, 0}));
  for (int i = 0; i < s.size(); ++i) EXPECT_EQ(s.Find(s.term(i)), i);
  EXPECT_FALSE(s.Find({0, 2}).has_value());
  EXPECT_EQ(s.TermName(*s.Find({1, 1}), {"board_x", "board_y"}), "board_x*board_y");
  EXPECT_EQ(s.TermName(*s.Find({2, 0})), "x1^2");
  EXPECT_EQ(s.TermName(0), "1");
}

TEST(ExponentSet, RejectionsNameTheProblem) {
  EXPECT_THAT(ErrorOf([] {
                ExponentSet::Tensor({2, -1});
              }),
              HasSubstr("degree along axis 2 must be at least 0, got -1"));
  EXPECT_THAT(ErrorOf([] { ExponentSet::Tensor({}); }), HasSubstr("at least 1"));
  EXPECT_THAT(ErrorOf([] {
                ExponentSet::DownwardClosed(2, {{0, 0}, {1, 1}});
              }),
              HasSubstr("not downward-closed: (1,1) is present but (0,1) is not"));
  EXPECT_THAT(ErrorOf([] {
                ExponentSet::DownwardClosed(2, {{0, 0}, {0, 0}});
              }),
              HasSubstr("(0,0) is listed twice"));
  EXPECT_THAT(ErrorOf([] {
                ExponentSet::DownwardClosed(2, {{0, 0, 0}});
              }),
              HasSubstr("has 3 exponents, expected 2"));
  EXPECT_THAT(ErrorOf([] { ExponentSet::DownwardClosed(1, {{-1}}); }),
              HasSubstr("negative exponent"));
  EXPECT_THAT(ErrorOf([] { ExponentSet::DownwardClosed(1, {}); }), HasSubstr("no terms"));
  EXPECT_THAT(ErrorOf([] { ExponentSet::TensorFlatIndex({3}, {2}); }),
              HasSubstr("exponent 3 along axis 1 is outside 0..2"));
  EXPECT_THAT(ErrorOf([] {
                ExponentSet::TensorMultiIndex(9, {2, 2});
              }),
              HasSubstr("index 9 is outside 0..8"));
  EXPECT_THAT(ErrorOf([] { ExponentSet::TotalDegree(2, -1); }),
              HasSubstr("total degree must be at least 0"));
  EXPECT_THAT(ErrorOf([] { ExponentSet::Tensor({1000, 1000}); }), HasSubstr("lower the degrees"));
}

}  // namespace
}  // namespace orthocal
