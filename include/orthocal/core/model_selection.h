#pragma once
// Choosing a model by held-out error, and excluding outliers in rounds that can be taken back:
// the same rules wherever orthocal chooses degrees or drops points (the plane's components, the
// camera's lens shape and corners, the photometry over the frame).
//
// The choice. Each candidate (a degree set, a lens shape) is scored once by its held-out error:
// leave-one-tag-out for the plane, cross-validation by view for the camera, two folds by view
// for the photometry. The best is the candidate of lowest error; the choice is the candidate
// with the fewest terms whose error is within a factor `tolerance` of the best's (of several
// with as few terms, the first in key order; the best itself when none within the tolerance
// has fewer terms). A term that lowers the held-out error by less than that is not worth its
// place: it costs conditioning and extrapolation, and the held-out figure cannot tell such
// candidates apart. Each use names its tolerance and why:
//   kPlaneDegreeTolerance       one pose: leave-one-tag-out on a few hundred corners
//   kLensShapeTolerance         many views: cross-validation by view on thousands
// The photometry over the frame still chooses by StepwiseChoice below, with a 2 % margin.

#include <limits>
#include <map>
#include <utility>
#include <vector>

namespace orthocal {

// Leave-one-tag-out residuals of a plane component scatter by about a percent between degree
// sets that fit equally well.
constexpr double kPlaneDegreeTolerance = 1.01;
// The closed-form cross-validation by view separates lens shapes to about a tenth of a percent
// on real sets, so a wider margin would give away accuracy for terms that cost nothing in
// held-out views.
constexpr double kLensShapeTolerance = 1.0025;
// Two folds by view of the photometry samples (relative level error) are the coarsest figure.
constexpr double kPhotometryDegreeMargin = 0.02;

// The rule above over `scores` (key → held-out error, +inf where a candidate could not be
// fitted), given the best key and its error; terms_of(key) counts a candidate's terms.
template <class Key, class TermsOf>
Key FewestTermsWithin(const std::map<Key, double>& scores, const Key& best, double best_score,
                      double tolerance, const TermsOf& terms_of) {
  Key choice = best;
  for (const auto& [key, score] : scores) {
    if (score <= tolerance * best_score && terms_of(key) < terms_of(choice)) choice = key;
  }
  return choice;
}

// The photometry's older rule, which the photometry over the frame still uses (moving it to
// FewestTermsWithin changes the demo's choice, from pixel degree 4 and intensity degree 2 to 2
// and 3; docs/development.md, "Model selection"): over the candidates in the order given, a
// candidate replaces the choice when its error is below (1 − margin) times the lowest error of
// the choices so far, or below (1 + margin) times it with fewer terms. Returns the choice and
// that lowest error (+inf, and the first key, when no error is finite).
template <class Key, class TermsOf>
std::pair<Key, double> StepwiseChoice(const std::vector<std::pair<Key, double>>& in_order,
                                      double margin, const TermsOf& terms_of) {
  double best = std::numeric_limits<double>::infinity();
  double best_terms = 0;
  Key choice = in_order.front().first;
  for (const auto& [key, score] : in_order) {
    const double terms = terms_of(key);
    if (score < best * (1 - margin) || (score < best * (1 + margin) && terms < best_terms)) {
      if (score < best) best = score;
      choice = key, best_terms = terms;
    }
  }
  return {choice, best};
}

// The key of lowest score, the first in key order among equals; `scores` must not be empty.
template <class Key>
std::pair<Key, double> BestOf(const std::map<Key, double>& scores) {
  auto best = scores.begin();
  for (auto it = scores.begin(); it != scores.end(); ++it) {
    if (it->second < best->second) best = it;
  }
  return {best->first, best->second};
}

// Outlier rounds that can be taken back. Up to `rounds` times: mark(state) marks the outliers of
// the current fit in *state and excludes them, returning how many (0 ends the rounds: nothing is
// left to exclude). keep(found, before) then judges them, `before` being the state the round
// started from; when it says no (too many at once: the model rather than the points is wrong),
// or refit(state, found) cannot fit without them (the degrees need those points), the round is
// taken back (*state = before) and the rounds end. After rounds that excluded points, the caller
// runs its search over models again: the choice was made with the outliers in.
struct OutlierRounds {
  int excluded = 0;    // in the rounds kept
  int rounds = 0;      // kept
  int taken_back = 0;  // what the round that was taken back had found; 0 when none was
};

template <class State, class Mark, class Keep, class Refit>
OutlierRounds RunOutlierRounds(State* state, int rounds, const Mark& mark, const Keep& keep,
                               const Refit& refit) {
  OutlierRounds out;
  for (int r = 0; r < rounds; ++r) {
    State before = *state;
    const int found = mark(state);
    if (found == 0) break;
    if (!keep(found, before) || !refit(state, found)) {
      *state = std::move(before);
      out.taken_back = found;
      break;
    }
    out.excluded += found;
    ++out.rounds;
  }
  return out;
}

}  // namespace orthocal
