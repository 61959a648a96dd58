#include "orthocal/core/orthonormal_basis.h"

#include <cmath>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "orthocal/core/lattice.h"
#include "test_support.h"

namespace orthocal {
namespace {

using ::orthocal::testing::CartesianLattice;
using ::orthocal::testing::ErrorOf;
using ::orthocal::testing::JitteredAxisValues;
using ::testing::HasSubstr;

// (1/W) Σ w_n u(x_n) u(x_n)ᵀ by brute force.
Eigen::MatrixXd Gram(const OrthonormalBasis& basis, const Eigen::MatrixXd& points,
                     const Eigen::VectorXd& weights) {
  const Eigen::MatrixXd u = basis.EvaluateRows(points);
  const Eigen::VectorXd w = weights.size() ? weights : Eigen::VectorXd::Ones(points.rows()).eval();
  return u.transpose() * w.asDiagonal() * u / w.sum();
}

double MaxOffIdentity(const Eigen::MatrixXd& g) {
  return (g - Eigen::MatrixXd::Identity(g.rows(), g.cols())).cwiseAbs().maxCoeff();
}

// A random downward-closed set: all terms with Σ_j weight_j·i_j ≤ budget inside the box.
ExponentSet RandomDownwardClosed(std::mt19937_64& rng, const std::vector<int>& box) {
  std::vector<MultiIndex> terms;
  const ExponentSet all = ExponentSet::Tensor(box);
  std::uniform_real_distribution<double> weight(0.5, 2.0);
  std::vector<double> w(box.size());
  for (double& v : w) v = weight(rng);
  double budget = 0.0;
  for (size_t j = 0; j < box.size(); ++j) budget += 0.6 * w[j] * box[j];
  for (int t = 0; t < all.size(); ++t) {
    double cost = 0.0;
    for (int j = 0; j < all.dims(); ++j) cost += w[j] * all.exponent(t, j);
    if (cost <= budget) terms.push_back(all.term(t));
  }
  return ExponentSet::DownwardClosed(all.dims(), terms);
}

struct RandomLattice {
  std::vector<std::vector<double>> axis_values;
  std::vector<int> degrees;
  Eigen::MatrixXd points;
};

RandomLattice MakeLattice(std::mt19937_64& rng, int dims) {
  RandomLattice l;
  for (int j = 0; j < dims; ++j) {
    const int n = 2 + static_cast<int>(rng() % 7);
    l.axis_values.push_back(JitteredAxisValues(rng, n, -3.0, 5.0));
    l.degrees.push_back(static_cast<int>(rng() % n));
  }
  l.points = CartesianLattice(l.axis_values);
  return l;
}

TEST(OrthonormalBasis, TensorIsOrthonormalOnRandomLattices) {
  std::mt19937_64 rng(21);
  for (int trial = 0; trial < 40; ++trial) {
    const RandomLattice l = MakeLattice(rng, 1 + trial % 3);
    const OrthonormalBasis basis = OrthonormalBasis::Tensor(
        ExponentSet::Tensor(l.degrees), l.axis_values, AxisScaling::FromPoints(l.points));
    EXPECT_LT(MaxOffIdentity(Gram(basis, l.points, Eigen::VectorXd())), 1e-12) << "trial " << trial;
    EXPECT_EQ(basis.total_weight(), static_cast<double>(l.points.rows()));
  }
}

TEST(OrthonormalBasis, GeneralIsOrthonormalOnWeightedScatteredPoints) {
  std::mt19937_64 rng(22);
  std::uniform_real_distribution<double> uniform(-2.0, 7.0);
  std::uniform_real_distribution<double> weight(0.1, 5.0);
  for (int trial = 0; trial < 30; ++trial) {
    const int dims = 1 + trial % 3;
    const ExponentSet e = ExponentSet::TotalDegree(dims, 2 + trial % 5);
    Eigen::MatrixXd points(3 * e.size() + 5, dims);
    for (Eigen::Index i = 0; i < points.size(); ++i) points.data()[i] = uniform(rng);
    Eigen::VectorXd w(points.rows());
    for (Eigen::Index i = 0; i < w.size(); ++i) w[i] = weight(rng);
    const OrthonormalBasis basis =
        OrthonormalBasis::OnPoints(e, points, w, AxisScaling::FromPoints(points));
    EXPECT_LT(MaxOffIdentity(Gram(basis, points, w)), 1e-12) << "trial " << trial;
    // Triangular, with a positive diagonal: u_i' = Σ_{i ≤ i'} γ_i'i e_i.
    const Eigen::MatrixXd& g = basis.gamma();
    EXPECT_EQ(g.triangularView<Eigen::StrictlyUpper>().toDenseMatrix().cwiseAbs().maxCoeff(), 0.0);
    EXPECT_GT(g.diagonal().minCoeff(), 0.0);
  }
}

TEST(OrthonormalBasis, RepeatedPointsActAsWeights) {
  Eigen::MatrixXd points(5, 1), unique(4, 1);
  points << 0.0, 1.0, 2.0, 3.0, 3.0;
  unique << 0.0, 1.0, 2.0, 3.0;
  const ExponentSet e = ExponentSet::Tensor({2});
  const AxisScaling s = AxisScaling::FromPoints(points);
  const auto repeated = OrthonormalBasis::OnPoints(e, points, Eigen::VectorXd(), s);
  const auto weighted = OrthonormalBasis::OnPoints(e, unique, Eigen::Vector4d(1, 1, 1, 2), s);
  EXPECT_LT((repeated.gamma() - weighted.gamma()).cwiseAbs().maxCoeff(), 1e-13);
  EXPECT_EQ(repeated.total_weight(), 5.0);
}

TEST(OrthonormalBasis, TensorEqualsGeneralOnCompleteLattices) {
  std::mt19937_64 rng(23);
  for (int trial = 0; trial < 40; ++trial) {
    const RandomLattice l = MakeLattice(rng, 2 + trial % 2);
    const ExponentSet e =
        trial % 3 == 0   ? ExponentSet::Tensor(l.degrees)
        : trial % 3 == 1 ? ExponentSet::TotalDegree(
                               l.degrees, *std::max_element(l.degrees.begin(), l.degrees.end()))
                         : RandomDownwardClosed(rng, l.degrees);
    const AxisScaling s = AxisScaling::FromPoints(l.points);
    const auto tensor = OrthonormalBasis::Tensor(e, l.axis_values, s);
    const auto general = OrthonormalBasis::OnPoints(e, l.points, Eigen::VectorXd(), s);
    EXPECT_LT((tensor.gamma() - general.gamma()).cwiseAbs().maxCoeff(), 1e-10)
        << "trial " << trial << " terms " << e.size();
    // And as functions, at points off the lattice.
    for (int k = 0; k < 5; ++k) {
      Eigen::VectorXd x = Eigen::VectorXd::Random(e.dims()) * 3.0;
      EXPECT_LT((tensor.Evaluate(x) - general.Evaluate(x)).cwiseAbs().maxCoeff(), 1e-9);
    }
    // A tensor basis's evaluation by 1-D recurrences matches its own γ form.
    const Eigen::VectorXd x = Eigen::VectorXd::Random(e.dims());
    Eigen::VectorXd e_x(e.size());
    for (int i = 0; i < e.size(); ++i) {
      e_x[i] = 1.0;
      for (int j = 0; j < e.dims(); ++j) e_x[i] *= std::pow(s.ToUnit(j, x[j]), e.exponent(i, j));
    }
    EXPECT_LT((tensor.gamma() * e_x - tensor.Evaluate(x)).cwiseAbs().maxCoeff(), 1e-10);
  }
}

TEST(OrthonormalBasis, RejectsWhatCannotBeFitted) {
  const ExponentSet e = ExponentSet::Tensor({1, 1});
  // The points lie on the line x2 = x1, so x2 is a combination of 1 and x1.
  Eigen::MatrixXd line(4, 2);
  line << 0, 0, 1, 1, 2, 2, 3, 3;
  EXPECT_THAT(ErrorOf([&] {
                OrthonormalBasis::OnPoints(e, line, Eigen::VectorXd(),
                                           AxisScaling::FromPoints(line), {"board_x", "board_y"});
              }),
              HasSubstr("term board_y is linearly dependent on the lower terms on these 4 distinct "
                        "points, so the point set is singular"));
  Eigen::MatrixXd few(3, 2);
  few << 0, 0, 1, 0, 0, 1;
  EXPECT_THAT(ErrorOf([&] {
                OrthonormalBasis::OnPoints(e, few, Eigen::VectorXd(), AxisScaling::FromPoints(few));
              }),
              HasSubstr("4 polynomial terms need at least 4 distinct points, got 3"));
  Eigen::MatrixXd flat(4, 2);
  flat << 0, 0, 1, 0, 2, 0, 3, 0;
  EXPECT_THAT(
      ErrorOf([&] {
        OrthonormalBasis::OnPoints(e, flat, Eigen::VectorXd(), AxisScaling::FromPoints(flat),
                                   {"board_x", "level"});
      }),
      HasSubstr("degree 1 along axis level needs at least 2 distinct values, the points have 1"));
  Eigen::MatrixXd bad = line;
  bad(2, 1) = std::numeric_limits<double>::infinity();
  EXPECT_THAT(ErrorOf([&] {
                OrthonormalBasis::OnPoints(e, bad, Eigen::VectorXd(), AxisScaling::Identity(2));
              }),
              HasSubstr("point 2 has a non-finite x2"));
  EXPECT_THAT(ErrorOf([&] {
                OrthonormalBasis::OnPoints(ExponentSet::Tensor({1, 1, 1}), line, Eigen::VectorXd(),
                                           AxisScaling::Identity(3));
              }),
              HasSubstr("the points have 2 coordinates"));
  EXPECT_THAT(ErrorOf([&] {
                OrthonormalBasis::Tensor(ExponentSet::Tensor({2, 3}), {{0, 1, 2}, {0, 1, 2}},
                                         AxisScaling::Identity(2), {"board_x", "level"});
              }),
              HasSubstr("degree 3 along axis level needs at least 4 distinct values"));
}

}  // namespace
}  // namespace orthocal
