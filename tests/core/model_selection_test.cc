#include "orthocal/core/model_selection.h"

#include <cmath>
#include <limits>
#include <map>
#include <string>
#include <vector>

#include <gtest/gtest.h>

namespace orthocal {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

TEST(ModelSelection, FewestTermsWithinTheToleranceOfTheBest) {
  // key = terms; score = held-out error.
  const std::map<int, double> scores = {{3, 1.5}, {6, 1.03}, {10, 1.009}, {15, 1.0}, {21, 1.2}};
  const auto terms = [](int k) { return k; };
  const auto [best, best_score] = BestOf(scores);
  EXPECT_EQ(best, 15);
  EXPECT_EQ(FewestTermsWithin(scores, best, best_score, 1.01, terms), 10);
  EXPECT_EQ(FewestTermsWithin(scores, best, best_score, 1.05, terms), 6);
  EXPECT_EQ(FewestTermsWithin(scores, best, best_score, 1.0, terms), 15);
  // Candidates that could not be fitted never win.
  const std::map<int, double> with_failures = {{1, kInf}, {4, 2.0}, {9, 2.0}};
  const auto [b, s] = BestOf(with_failures);
  EXPECT_EQ(b, 4);  // the first of equal scores
  EXPECT_EQ(FewestTermsWithin(with_failures, b, s, 1.1, terms), 4);
}

TEST(ModelSelection, StepwiseChoiceMovesOnlyForClearGainsOrFewerTerms) {
  // The photometry's (pixel, intensity) degrees: measured two-fold errors of the demo's 20 views.
  using Key = std::pair<int, int>;
  const std::vector<std::pair<Key, double>> in_order = {
      {{2, 1}, 0.105449},  {{2, 2}, 0.0234242}, {{2, 3}, 0.0231141}, {{4, 1}, 0.105464},
      {{4, 2}, 0.0228478}, {{4, 3}, 0.0227674}, {{6, 1}, 0.105281},  {{6, 2}, 0.0231773}};
  const auto terms = [](const Key& k) {
    return (k.first + 1) * (k.first + 2) / 2 * (k.second + 1);
  };
  const auto [choice, best] = StepwiseChoice(in_order, 0.02, terms);
  // (2,2) is 78 % better than (2,1); (4,2) is over 2 % better than (2,2); nothing after is.
  EXPECT_EQ(choice, Key(4, 2));
  EXPECT_EQ(best, 0.0228478);
  // FewestTermsWithin on the same scores takes (2,3): within 2 % of the best with 24 terms.
  std::map<Key, double> scores(in_order.begin(), in_order.end());
  const auto [b, s] = BestOf(scores);
  EXPECT_EQ(FewestTermsWithin(scores, b, s, 1.02, terms), Key(2, 3));
}

TEST(ModelSelection, OutlierRoundsStopWhenNothingIsLeftAndTakeBackWhatIsRefused) {
  // State: the values still in; each round drops those beyond 3 × the smallest.
  struct State {
    std::vector<double> in;
  };
  auto mark = [](State* s) {
    std::vector<double> keep;
    const double lo = *std::min_element(s->in.begin(), s->in.end());
    for (double v : s->in) {
      if (v <= 3 * lo) keep.push_back(v);
    }
    const int found = static_cast<int>(s->in.size() - keep.size());
    s->in = keep;
    return found;
  };
  auto refit = [](State*, int) { return true; };
  State s{{1, 2, 2.5, 10, 100}};
  const OutlierRounds r = RunOutlierRounds(
      &s, 3, mark, [](int, const State&) { return true; }, refit);
  EXPECT_EQ(r.excluded, 2);
  EXPECT_EQ(r.rounds, 1);  // the second round found none
  EXPECT_EQ(r.taken_back, 0);
  EXPECT_EQ(s.in.size(), 3u);
  // Refusing more than one at a time takes the round back, whole.
  State t{{1, 2, 2.5, 10, 100}};
  const OutlierRounds q = RunOutlierRounds(
      &t, 3, mark, [](int found, const State&) { return found <= 1; }, refit);
  EXPECT_EQ(q.excluded, 0);
  EXPECT_EQ(q.taken_back, 2);
  EXPECT_EQ(t.in.size(), 5u);
  // A refit that fails takes its round back too.
  State u{{1, 2, 2.5, 10, 100}};
  const OutlierRounds f = RunOutlierRounds(
      &u, 3, mark, [](int, const State&) { return true; }, [](State*, int) { return false; });
  EXPECT_EQ(f.excluded, 0);
  EXPECT_EQ(u.in.size(), 5u);
}

}  // namespace
}  // namespace orthocal
