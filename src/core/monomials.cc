#include "orthocal/core/monomials.h"

#include <cmath>

namespace orthocal {

int MonomialScratchSize(const ExponentSet& exponents) {
  int size = 0;
  for (int s : exponents.max_degrees()) size += s + 1;
  return size;
}

void EvaluateMonomials(const ExponentSet& exponents, const double* t, double* powers, double* out) {
  const int dims = exponents.dims();
  const std::vector<int>& s = exponents.max_degrees();
  // powers holds t_j^0..t_j^{s_j} for each axis in turn.
  double* axis_powers[16];
  std::vector<double*> many;
  double** offsets = axis_powers;
  if (dims > 16) {
    many.resize(dims);
    offsets = many.data();
  }
  double* p = powers;
  for (int j = 0; j < dims; ++j) {
    offsets[j] = p;
    p[0] = 1.0;
    for (int e = 1; e <= s[j]; ++e) p[e] = p[e - 1] * t[j];
    p += s[j] + 1;
  }
  const int terms = exponents.size();
  for (int i = 0; i < terms; ++i) {
    double v = offsets[0][exponents.exponent(i, 0)];
    for (int j = 1; j < dims; ++j) v *= offsets[j][exponents.exponent(i, j)];
    out[i] = v;
  }
}

void EvaluateMonomialsWithGradient(const ExponentSet& exponents, const double* t, double* powers,
                                   double* e, double* gradient) {
  const int dims = exponents.dims();
  const int terms = exponents.size();
  const std::vector<int>& s = exponents.max_degrees();
  const int scratch = MonomialScratchSize(exponents);
  // powers: t_j^k for each axis in turn, then k·t_j^(k−1) in the same layout.
  int offset_small[8];
  std::vector<int> offset_large;
  int* offset = offset_small;
  if (dims > 8) {
    offset_large.resize(static_cast<size_t>(dims));
    offset = offset_large.data();
  }
  int at = 0;
  for (int j = 0; j < dims; ++j) {
    offset[j] = at;
    double* p = powers + at;
    double* d = powers + scratch + at;
    p[0] = 1.0;
    d[0] = 0.0;
    for (int k = 1; k <= s[j]; ++k) {
      p[k] = p[k - 1] * t[j];
      d[k] = k * p[k - 1];
    }
    at += s[j] + 1;
  }
  const double* derivative = powers + scratch;
  if (dims == 3) {
    const double *p0 = powers + offset[0], *p1 = powers + offset[1], *p2 = powers + offset[2];
    const double *d0 = derivative + offset[0], *d1 = derivative + offset[1],
                 *d2 = derivative + offset[2];
    double *g0 = gradient, *g1 = gradient + terms, *g2 = gradient + 2 * terms;
    for (int i = 0; i < terms; ++i) {
      const int a = exponents.exponent(i, 0), b = exponents.exponent(i, 1),
                c = exponents.exponent(i, 2);
      const double yz = p1[b] * p2[c];
      e[i] = p0[a] * yz;
      g0[i] = d0[a] * yz;
      g1[i] = p0[a] * d1[b] * p2[c];
      g2[i] = p0[a] * p1[b] * d2[c];
    }
    return;
  }
  for (int i = 0; i < terms; ++i) {
    double v = 1.0;
    for (int j = 0; j < dims; ++j) v *= powers[offset[j] + exponents.exponent(i, j)];
    e[i] = v;
    for (int j = 0; j < dims; ++j) {
      double g = derivative[offset[j] + exponents.exponent(i, j)];
      for (int k = 0; k < dims && g != 0.0; ++k) {
        if (k != j) g *= powers[offset[k] + exponents.exponent(i, k)];
      }
      gradient[j * terms + i] = g;
    }
  }
}

void EvaluateMonomialDerivative(const ExponentSet& exponents, const double* t,
                                const MultiIndex& alpha, double* out) {
  for (int i = 0; i < exponents.size(); ++i) {
    double v = 1.0;
    for (int j = 0; j < exponents.dims() && v != 0.0; ++j) {
      const int e = exponents.exponent(i, j), a = j < static_cast<int>(alpha.size()) ? alpha[j] : 0;
      if (e < a) {
        v = 0.0;
        break;
      }
      for (int k = 0; k < a; ++k) v *= e - k;
      for (int k = 0; k < e - a; ++k) v *= t[j];
    }
    out[i] = v;
  }
}

Eigen::MatrixXd MonomialMatrix(const ExponentSet& exponents, const AxisScaling& scaling,
                               const Eigen::MatrixXd& points) {
  Eigen::MatrixXd out(points.rows(), exponents.size());
  std::vector<double> t(exponents.dims()), powers(MonomialScratchSize(exponents));
  Eigen::VectorXd row(exponents.size());
  for (Eigen::Index n = 0; n < points.rows(); ++n) {
    for (int j = 0; j < exponents.dims(); ++j) t[j] = scaling.ToUnit(j, points(n, j));
    EvaluateMonomials(exponents, t.data(), powers.data(), row.data());
    out.row(n) = row.transpose();
  }
  return out;
}

Eigen::MatrixXd ScaledToOriginalMonomials(const ExponentSet& exponents,
                                          const AxisScaling& scaling) {
  const int m = exponents.size();
  const int dims = exponents.dims();
  Eigen::MatrixXd T = Eigen::MatrixXd::Zero(m, m);
  // ((x − c)/h)^e = Σ_l C(e, l) x^l (−c)^{e−l} / h^e, per axis; then multiply the axes out.
  auto binomial = [](int n, int k) {
    double r = 1.0;
    for (int i = 1; i <= k; ++i) r = r * (n - k + i) / i;
    return r;
  };
  for (int i = 0; i < m; ++i) {
    const MultiIndex e = exponents.term(i);
    MultiIndex l(dims, 0);
    // Enumerate all l ≤ e componentwise.
    while (true) {
      double coef = 1.0;
      for (int j = 0; j < dims; ++j) {
        const double c = scaling.center()[j];
        const double h = scaling.half_range()[j];
        coef *= binomial(e[j], l[j]) * std::pow(-c, e[j] - l[j]) / std::pow(h, e[j]);
      }
      // A downward-closed set holds every divisor of its terms.
      const std::optional<int> target = exponents.Find(l);
      T(i, *target) += coef;
      int j = 0;
      while (j < dims && l[j] == e[j]) l[j++] = 0;
      if (j == dims) break;
      ++l[j];
    }
  }
  return T;
}

}  // namespace orthocal
