// The same data fitted six ways: the orthonormal recursive estimator on the tensor basis (17)
// and on the general basis (two constructions), Eigen dense least squares (Householder QR, and LDLT
// of the normal equations), and Ceres. Plus streaming 10⁶ observations through (13) against a plain
// loop that evaluates the basis and accumulates. docs/performance.md records the ratios.
#include <cstdio>
#include <cstdlib>
#include <random>
#include <string>
#include <vector>

#include <Eigen/Cholesky>
#include <Eigen/QR>
#include <benchmark/benchmark.h>

#include "bench_ratios.h"
#include "orthocal/core/lattice.h"
#include "orthocal/core/monomials.h"
#include "orthocal/core/polynomial_fit.h"
#include "orthocal/core/recursive_estimator.h"
#include "orthocal/core/scattered_fit.h"
#include "orthocal/crosscheck/ceres_polynomial_fit.h"

namespace orthocal {
namespace {

struct Problem {
  std::string name;
  ExponentSet exponents = ExponentSet::Tensor({0});
  std::vector<std::vector<double>> axis_values;
  AxisScaling scaling;
  Eigen::MatrixXd x, z;
};

// A camera-like lattice: board (x, y) in metres, levels, pixel + intensity with noise.
Problem MakeProblem(const std::string& name, int nx, int ny, int nl, std::vector<int> degrees) {
  Problem p;
  p.name = name;
  p.exponents = ExponentSet::Tensor(degrees);
  std::vector<double> xs(nx), ys(ny), ls(nl);
  for (int i = 0; i < nx; ++i) xs[i] = 0.01 * i;
  for (int i = 0; i < ny; ++i) ys[i] = 0.01 * i;
  for (int i = 0; i < nl; ++i) ls[i] = (i + 1.0) / nl;
  p.axis_values = {xs, ys, ls};
  const int n = nx * ny * nl;
  p.x.resize(n, 3);
  p.z.resize(n, 3);
  std::mt19937_64 rng(1);
  std::normal_distribution<double> noise(0.0, 0.05);
  int row = 0;
  for (double l : ls) {
    for (double y : ys) {
      for (double x : xs) {
        const double u = x - xs.back() / 2, v = y - ys.back() / 2;
        const double r2 = (u * u + v * v) / (xs.back() * xs.back());
        p.x.row(row) << x, y, l;
        p.z.row(row) << 640 + 4000 * u * (1 - 0.3 * r2) + noise(rng),
            480 + 4000 * v * (1 - 0.3 * r2) + noise(rng),
            200 * std::pow(l, 0.45) * (1 - 0.4 * r2) + noise(rng);
        ++row;
      }
    }
  }
  p.scaling = AxisScaling::FromPoints(p.x);
  return p;
}

const Problem& PaperSize() {
  static const Problem p = MakeProblem("paper_75x18", 5, 5, 3, {2, 2, 1});
  return p;
}
const Problem& LargeSize() {
  static const Problem p = MakeProblem("lattice_4500x196", 30, 30, 5, {6, 6, 3});
  return p;
}

Eigen::MatrixXd EstimateWith(const OrthonormalBasis& basis, const Problem& p) {
  RecursiveEstimator estimator(basis, 3);
  for (Eigen::Index n = 0; n < p.x.rows(); ++n) {
    const Eigen::Vector3d xn = p.x.row(n).transpose(), zn = p.z.row(n).transpose();
    estimator.Add(xn.data(), zn.data());  // (13)
  }
  return basis.gamma().transpose() * estimator.Coefficients();  // (14), then a = Γᵀc
}

Eigen::MatrixXd OrthonormalTensor(const Problem& p) {
  return EstimateWith(OrthonormalBasis::Tensor(p.exponents, p.axis_values, p.scaling), p);
}

// The general basis as the camera model fits it (FitScattered): (17) on the marginals, one
// Cholesky step, and (13)/(14) in batch form.
Eigen::MatrixXd OrthonormalGeneral(const Problem& p) {
  return FitScattered(p.exponents, p.x, p.z, p.scaling).map.coefficients();
}

// The general basis as the plane calibration builds it for its inverse (OnPoints: merged
// points, monomial start, CholeskyQR2), then the streaming estimator.
Eigen::MatrixXd OrthonormalGeneralMonomial(const Problem& p) {
  return EstimateWith(OrthonormalBasis::OnPoints(p.exponents, p.x, Eigen::VectorXd(), p.scaling),
                      p);
}

Eigen::MatrixXd MonomialMatrix(const Problem& p) {
  return orthocal::MonomialMatrix(p.exponents, p.scaling, p.x);
}

Eigen::MatrixXd EigenQr(const Problem& p) { return MonomialMatrix(p).householderQr().solve(p.z); }

Eigen::MatrixXd EigenLdlt(const Problem& p) {
  const Eigen::MatrixXd e = MonomialMatrix(p);
  return (e.transpose() * e).ldlt().solve(e.transpose() * p.z);
}

Eigen::MatrixXd Ceres(const Problem& p) {
  // Only the exponents and the scaling of the basis are used.
  static const OrthonormalBasis paper =
      OrthonormalBasis::Tensor(PaperSize().exponents, PaperSize().axis_values, PaperSize().scaling);
  static const OrthonormalBasis large =
      OrthonormalBasis::Tensor(LargeSize().exponents, LargeSize().axis_values, LargeSize().scaling);
  return FitWithCeres(&p == &PaperSize() ? paper : large, p.x, p.z).coefficients;
}

using Method = Eigen::MatrixXd (*)(const Problem&);

void RegisterFitBenchmarks() {
  const std::pair<const char*, Method> methods[] = {
      {"orthonormal_tensor", OrthonormalTensor},
      {"orthonormal_general", OrthonormalGeneral},
      {"orthonormal_general_monomial", OrthonormalGeneralMonomial},
      {"eigen_householder_qr", EigenQr},
      {"eigen_normal_ldlt", EigenLdlt},
      {"ceres", Ceres}};
  const std::pair<const char*, const Problem* (*)()> problems[] = {
      {"paper", [] { return &PaperSize(); }}, {"large", [] { return &LargeSize(); }}};
  for (const auto& [suffix, problem] : problems) {
    for (const auto& [name, method] : methods) {
      const std::string label = std::string("Fit/") + name + "/" + suffix;
      benchmark::RegisterBenchmark(label.c_str(),
                                   [method = method, problem = problem](benchmark::State& state) {
                                     const Problem& p = *problem();
                                     for (auto _ : state) benchmark::DoNotOptimize(method(p));
                                   });
    }
    benchmark::RegisterBenchmark(
        (std::string("Fit/with_diagnostics/") + suffix).c_str(),
        [problem = problem](benchmark::State& state) {
          const Problem& p = *problem();
          for (auto _ : state) {
            benchmark::DoNotOptimize(PolynomialFit::Fit(p.exponents, p.x, p.z));
          }
        });
  }
}

// Streaming: 10⁶ observations cycling over the large lattice, 196 terms, 3 components.
constexpr int kStream = 1000000;

void BM_StreamEstimator(benchmark::State& state) {
  const Problem& p = LargeSize();
  const OrthonormalBasis basis = OrthonormalBasis::Tensor(p.exponents, p.axis_values, p.scaling);
  for (auto _ : state) {
    RecursiveEstimator estimator(basis, 3);
    for (int n = 0; n < kStream; ++n) {
      const Eigen::Index row = n % p.x.rows();
      const Eigen::Vector3d xn = p.x.row(row).transpose(), zn = p.z.row(row).transpose();
      estimator.Add(xn.data(), zn.data());
    }
    benchmark::DoNotOptimize(estimator.Coefficients());
  }
  state.SetItemsProcessed(state.iterations() * kStream);
}
BENCHMARK(BM_StreamEstimator)->Name("Stream/estimator")->Unit(benchmark::kMillisecond);

// The baseline: the least a streaming fit must do per point — evaluate the 1-D recurrences,
// multiply them into the 196 basis values, and add u·zᵀ into b — written as one bare loop.
void BM_StreamPlainLoop(benchmark::State& state) {
  const Problem& p = LargeSize();
  const OrthonormalBasis basis = OrthonormalBasis::Tensor(p.exponents, p.axis_values, p.scaling);
  const int m = basis.size();
  std::vector<int> ex(3 * m);
  for (int i = 0; i < m; ++i) {
    for (int j = 0; j < 3; ++j) ex[3 * i + j] = p.exponents.exponent(i, j);
  }
  double v[3][16];
  for (auto _ : state) {
    std::vector<double> b(3 * m, 0.0);
    for (int n = 0; n < kStream; ++n) {
      const Eigen::Index row = n % p.x.rows();
      for (int j = 0; j < 3; ++j)
        basis.factors()[j].Evaluate(p.scaling.ToUnit(j, p.x(row, j)), v[j]);
      const double z0 = p.z(row, 0), z1 = p.z(row, 1), z2 = p.z(row, 2);
      for (int i = 0; i < m; ++i) {
        const double u = v[0][ex[3 * i]] * v[1][ex[3 * i + 1]] * v[2][ex[3 * i + 2]];
        b[3 * i] += u * z0;
        b[3 * i + 1] += u * z1;
        b[3 * i + 2] += u * z2;
      }
    }
    benchmark::DoNotOptimize(b.data());
  }
  state.SetItemsProcessed(state.iterations() * kStream);
}
BENCHMARK(BM_StreamPlainLoop)->Name("Stream/plain_loop")->Unit(benchmark::kMillisecond);

// What streaming costs without an orthonormal basis: accumulating the normal equations EᵀE.
void BM_StreamNormalEquations(benchmark::State& state) {
  const Problem& p = LargeSize();
  const int m = p.exponents.size();
  std::vector<double> powers(MonomialScratchSize(p.exponents));
  Eigen::VectorXd e(m);
  for (auto _ : state) {
    Eigen::MatrixXd ete = Eigen::MatrixXd::Zero(m, m);
    Eigen::MatrixXd etz = Eigen::MatrixXd::Zero(m, 3);
    for (int n = 0; n < kStream; ++n) {
      const Eigen::Index row = n % p.x.rows();
      const Eigen::Vector3d t = p.scaling.ToUnit(p.x.row(row).transpose());
      EvaluateMonomials(p.exponents, t.data(), powers.data(), e.data());
      ete.selfadjointView<Eigen::Lower>().rankUpdate(e);
      etz.noalias() += e * p.z.row(row);
    }
    benchmark::DoNotOptimize(ete.data());
  }
  state.SetItemsProcessed(state.iterations() * kStream);
}
BENCHMARK(BM_StreamNormalEquations)
    ->Name("Stream/monomial_normal_equations")
    ->Unit(benchmark::kMillisecond);

// All methods must give the same answer before their times mean anything.
void CheckAgreement() {
  for (const Problem* p : {&PaperSize(), &LargeSize()}) {
    const Eigen::MatrixXd reference = EigenQr(*p);
    const double scale = reference.cwiseAbs().maxCoeff();
    const std::pair<const char*, Eigen::MatrixXd> methods[] = {
        {"orthonormal_tensor", OrthonormalTensor(*p)},
        {"orthonormal_general", OrthonormalGeneral(*p)},
        {"orthonormal_general_monomial", OrthonormalGeneralMonomial(*p)},
        {"eigen_normal_ldlt", EigenLdlt(*p)},
        {"ceres", Ceres(*p)}};
    for (const auto& [name, a] : methods) {
      const double difference = (a - reference).cwiseAbs().maxCoeff() / scale;
      std::printf("check %-18s %-20s max relative coefficient difference to QR %.1e\n",
                  p->name.c_str(), name, difference);
      if (difference > 1e-6) {
        std::fprintf(stderr, "fit_bench: %s disagrees on %s\n", name, p->name.c_str());
        std::exit(1);
      }
    }
  }
}

}  // namespace
}  // namespace orthocal

int main(int argc, char** argv) {
  orthocal::CheckAgreement();
  orthocal::RegisterFitBenchmarks();
  return orthocal::bench::RunWithRatios(
      argc, argv,
      {{"ceres / orthonormal tensor, paper 75 x 18", "Fit/ceres/paper",
        "Fit/orthonormal_tensor/paper"},
       {"ceres / orthonormal tensor, lattice 4500 x 196", "Fit/ceres/large",
        "Fit/orthonormal_tensor/large"},
       {"ceres / orthonormal general, paper", "Fit/ceres/paper", "Fit/orthonormal_general/paper"},
       {"ceres / orthonormal general, lattice", "Fit/ceres/large", "Fit/orthonormal_general/large"},
       {"ceres / orthonormal general (monomial start), lattice", "Fit/ceres/large",
        "Fit/orthonormal_general_monomial/large"},
       {"orthonormal general / eigen QR, lattice", "Fit/orthonormal_general/large",
        "Fit/eigen_householder_qr/large"},
       {"orthonormal general / eigen QR, paper", "Fit/orthonormal_general/paper",
        "Fit/eigen_householder_qr/paper"},
       {"eigen QR / orthonormal tensor, paper", "Fit/eigen_householder_qr/paper",
        "Fit/orthonormal_tensor/paper"},
       {"eigen QR / orthonormal tensor, lattice", "Fit/eigen_householder_qr/large",
        "Fit/orthonormal_tensor/large"},
       {"eigen LDLT / orthonormal tensor, paper", "Fit/eigen_normal_ldlt/paper",
        "Fit/orthonormal_tensor/paper"},
       {"eigen LDLT / orthonormal tensor, lattice", "Fit/eigen_normal_ldlt/large",
        "Fit/orthonormal_tensor/large"},
       {"general / tensor basis, lattice", "Fit/orthonormal_general/large",
        "Fit/orthonormal_tensor/large"},
       {"with diagnostics / tensor fit alone, lattice", "Fit/with_diagnostics/large",
        "Fit/orthonormal_tensor/large"},
       {"estimator / plain loop, streaming 1e6 x 196", "Stream/estimator", "Stream/plain_loop"},
       {"monomial normal equations / estimator, streaming", "Stream/monomial_normal_equations",
        "Stream/estimator"}});
}
