// orthocal paper: reproduces the worked example of V. P. Sizov's paper
// (docs/paper-reproduction.md).
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <iostream>
#include <memory>
#include <string>

#include <nlohmann/json.hpp>

#include "cli_support.h"
#include "orthocal/paper/paper_example.h"

namespace orthocal::cli {
namespace {

using Json = nlohmann::ordered_json;
using paper::PaperValues;

struct PaperArgs {
  bool json = false;
  int seeds = 1000;
  std::uint64_t seed = 1;
};

std::vector<double> ToVector(const Eigen::RowVectorXd& row) {
  return std::vector<double>(row.data(), row.data() + row.size());
}

Json StatisticJson(const paper::Statistic& s, double bound) {
  Json j = {{"mean", s.mean}, {"stddev", s.stddev}, {"median", s.median},
            {"p05", s.p05},   {"p95", s.p95},       {"max", s.max}};
  if (bound > 0.0) {
    j["paper_bound"] = bound;
    j["fraction_within_paper_bound"] = s.fraction_within_paper;
  }
  return j;
}

Json TrialJson(const paper::TrialErrors& e) {
  return {{"forward_coefficient_error_max", e.coefficient_max},
          {"forward_orthonormal_coefficient_error_max", e.orthonormal_coefficient_max},
          {"residual_coordinate_max", e.coordinate_max},
          {"residual_coordinate_rms", e.coordinate_rms},
          {"residual_brightness_max", e.brightness_max},
          {"residual_brightness_rms", e.brightness_rms},
          {"inverse_gamma_16_1_on_estimated_y", e.inverse_gamma_16_1}};
}

Json ReproductionJson(const paper::Reproduction& r, int seeds) {
  Json j;
  j["source"] =
      "V. P. Sizov, calibration of multidimensional sensors with orthonormal polynomials (1986)";
  j["lattice"] = {
      {"points", 75},
      {"axis_values", {{-1.0, -0.5, 0.0, 0.5, 1.0}, {-1.0, -0.5, 0.0, 0.5, 1.0}, {0.0, 0.5, 1.0}}},
      {"degrees", {2, 2, 1}},
      {"terms", 18},
      {"cycles", 1}};
  Json v = Json::object();
  const char* names[3] = {"x1", "x2", "x3"};
  for (int axis = 0; axis < 3; ++axis) {
    Json list = Json::array();
    for (Eigen::Index d = 0; d < r.v[axis].rows(); ++d) {
      const Eigen::RowVectorXd row = r.v[axis].row(d);
      list.push_back({{"degree", d},
                      {"coefficients", ToVector(row)},
                      {"text", paper::FormatPolynomial1D(row.transpose(), names[axis])}});
    }
    v[names[axis]] = list;
  }
  j["v"] = v;
  j["v_paper"] = {{"v1_x1", {0.0, PaperValues::kV1}},
                  {"v2_x1", {PaperValues::kV2Constant, 0.0, PaperValues::kV2Square}},
                  {"v1_x3", {PaperValues::kV3Constant, PaperValues::kV3Linear}}};
  j["gamma_16"] = {{"gamma_16_0", r.gamma_16[0]},
                   {"gamma_16_1", r.gamma_16[1]},
                   {"paper_gamma_16_0", 0.0},
                   {"paper_gamma_16_1", PaperValues::kGamma16_1},
                   {"row", ToVector(r.gamma_16)}};
  j["inverse_gamma_16"] = {{"on_true_y",
                            {{"gamma_16_0", r.inverse_gamma_16_true_y[0]},
                             {"gamma_16_1", r.inverse_gamma_16_true_y[1]},
                             {"row", ToVector(r.inverse_gamma_16_true_y)}}},
                           {"on_estimated_y_seed",
                            {{"seed", r.seed},
                             {"gamma_16_0", r.inverse_gamma_16_estimated_y[0]},
                             {"gamma_16_1", r.inverse_gamma_16_estimated_y[1]},
                             {"row", ToVector(r.inverse_gamma_16_estimated_y)}}},
                           {"paper_gamma_16_0", 0.0},
                           {"paper_gamma_16_1", PaperValues::kInverseGamma16_1}};
  j["original_distortion"] = {{"coordinate_max", r.original_coordinate_max},
                              {"brightness_max", r.original_brightness_max},
                              {"paper_coordinate_max", PaperValues::kOriginalCoordinate},
                              {"paper_brightness_max", PaperValues::kOriginalBrightness}};
  j["paper_bounds"] = {{"forward_coefficient_error_max", PaperValues::kCoefficientError},
                       {"residual_coordinate_max", PaperValues::kCoordinateResidual},
                       {"residual_brightness_max", PaperValues::kBrightnessResidual}};
  j["seed"] = r.seed;
  j["seeds"] = seeds;
  Json scenarios = Json::array();
  for (size_t i = 0; i < r.monte_carlo.size(); ++i) {
    const paper::MonteCarlo& mc = r.monte_carlo[i];
    scenarios.push_back(
        {{"key", mc.scenario.key},
         {"description", mc.scenario.description},
         {"sigma", mc.scenario.sigma},
         {"sigma2", mc.scenario.sigma * mc.scenario.sigma},
         {"q", mc.scenario.q},
         {"prior", "zero"},
         {"cycles", 1},
         {"single_seed", TrialJson(r.single[i])},
         {"monte_carlo",
          {{"trials", mc.trials},
           {"forward_coefficient_error_max",
            StatisticJson(mc.coefficient_max, PaperValues::kCoefficientError)},
           {"forward_orthonormal_coefficient_error_max",
            StatisticJson(mc.orthonormal_coefficient_max, PaperValues::kCoefficientError)},
           {"residual_coordinate_max",
            StatisticJson(mc.coordinate_max, PaperValues::kCoordinateResidual)},
           {"residual_coordinate_rms",
            StatisticJson(mc.coordinate_rms, PaperValues::kCoordinateResidual)},
           {"residual_brightness_max",
            StatisticJson(mc.brightness_max, PaperValues::kBrightnessResidual)},
           {"residual_brightness_rms",
            StatisticJson(mc.brightness_rms, PaperValues::kBrightnessResidual)},
           {"inverse_gamma_16_1_on_estimated_y", StatisticJson(mc.inverse_gamma_16_1, 0.0)}}}});
  }
  j["scenarios"] = scenarios;
  j["ceres_crosscheck"] = {{"seed", r.seed},
                           {"scenario", "paper"},
                           {"coefficients", "scaled monomial"},
                           {"max_abs_difference_q0", r.ceres_difference_q0},
                           {"max_abs_difference_q1_prior", r.ceres_difference_q1},
                           {"largest_coefficient", r.coefficient_scale},
                           {"converged", r.ceres_converged}};
  return j;
}

std::string FixedOrZero(double v, int decimals = 4) {
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), "%.*f", decimals, std::abs(v) < 0.5e-12 ? 0.0 : v);
  return buffer;
}

void PrintRow(const std::string& label, const std::string& ours, const std::string& paper_value) {
  std::printf("  %-48s %-24s %s\n", label.c_str(), ours.c_str(), paper_value.c_str());
}

void PrintTable(const paper::Reproduction& r, int seeds) {
  std::printf("orthocal paper: the worked example of V. P. Sizov (1986), sensor (18)\n");
  std::printf(
      "lattice 5 x 5 x 3 = 75 points, degrees (2, 2, 1) = 18 terms, one cycle (r = 1), "
      "zero prior\n\n");
  std::printf("Exact quantities of the lattice\n");
  PrintRow("", "orthocal", "paper");
  PrintRow("v1(x1)", paper::FormatPolynomial1D(r.v[0].row(1).transpose(), "x1"), "1.414*x1");
  PrintRow("v2(x1)", paper::FormatPolynomial1D(r.v[0].row(2).transpose(), "x1"),
           "-1.195 + 2.390*x1^2");
  PrintRow("v1(x2)", paper::FormatPolynomial1D(r.v[1].row(1).transpose(), "x2"), "1.414*x2");
  PrintRow("v2(x2)", paper::FormatPolynomial1D(r.v[1].row(2).transpose(), "x2"),
           "-1.195 + 2.390*x2^2");
  PrintRow("v1(x3)", paper::FormatPolynomial1D(r.v[2].row(1).transpose(), "x3"),
           "-1.225 + 2.450*x3");
  PrintRow("gamma 16,0 ; gamma 16,1 (tensor basis, 17)",
           FixedOrZero(r.gamma_16[0], 3) + " ; " + FixedOrZero(r.gamma_16[1], 3), "0 ; 2.070");
  PrintRow("gamma-bar 16,0 ; 16,1 on noise-free y(n)",
           FixedOrZero(r.inverse_gamma_16_true_y[0], 3) + " ; " +
               FixedOrZero(r.inverse_gamma_16_true_y[1], 3),
           "0 ; 2.009");
  PrintRow("gamma-bar 16,0 ; 16,1 on estimated y(n), seed " + std::to_string(r.seed).substr(0, 6),
           FixedOrZero(r.inverse_gamma_16_estimated_y[0], 3) + " ; " +
               FixedOrZero(r.inverse_gamma_16_estimated_y[1], 3),
           "");
  PrintRow("original max distortion, coordinates", FixedOrZero(r.original_coordinate_max, 3),
           "0.496");
  PrintRow("original max distortion, brightness", FixedOrZero(r.original_brightness_max, 3),
           "0.360");

  std::printf(
      "\nNoise experiment: seed %llu, and a Monte Carlo over %d seeds "
      "(median [5%%, 95%%], share of seeds within the paper's bound)\n",
      static_cast<unsigned long long>(r.seed), seeds);
  for (size_t i = 0; i < r.monte_carlo.size(); ++i) {
    const paper::MonteCarlo& mc = r.monte_carlo[i];
    const paper::TrialErrors& one = r.single[i];
    std::printf("\n  %s%s\n", mc.scenario.description.c_str(),
                mc.trials == 1 ? " (deterministic)" : "");
    std::printf("  %-40s %8s  %-26s %8s %7s\n", "", "seed", "Monte Carlo", "within", "paper");
    auto line = [&](const char* label, double single, const paper::Statistic& s, double bound) {
      const std::string mc_text =
          mc.trials == 1
              ? ""
              : FixedOrZero(s.median) + " [" + FixedOrZero(s.p05) + ", " + FixedOrZero(s.p95) + "]";
      const std::string within =
          bound > 0.0 ? FixedOrZero(100.0 * s.fraction_within_paper, 1) + "%" : std::string();
      const std::string paper_text = bound > 0.0 ? FixedOrZero(bound, 3) : std::string();
      std::printf("  %-40s %8s  %-26s %8s %7s\n", label, FixedOrZero(single).c_str(),
                  mc_text.c_str(), within.c_str(), paper_text.c_str());
    };
    line("max forward coefficient error", one.coefficient_max, mc.coefficient_max,
         PaperValues::kCoefficientError);
    line("max orthonormal-coefficient error", one.orthonormal_coefficient_max,
         mc.orthonormal_coefficient_max, PaperValues::kCoefficientError);
    line("max residual after (20), coordinates", one.coordinate_max, mc.coordinate_max,
         PaperValues::kCoordinateResidual);
    line("RMS residual after (20), coordinates", one.coordinate_rms, mc.coordinate_rms,
         PaperValues::kCoordinateResidual);
    line("max residual after (20), brightness", one.brightness_max, mc.brightness_max,
         PaperValues::kBrightnessResidual);
    line("RMS residual after (20), brightness", one.brightness_rms, mc.brightness_rms,
         PaperValues::kBrightnessResidual);
    line("gamma-bar 16,1 on estimated y(n)", one.inverse_gamma_16_1, mc.inverse_gamma_16_1, 0.0);
  }
  char q0[32], q1[32], scale[32];
  std::snprintf(q0, sizeof(q0), "%.2e", r.ceres_difference_q0);
  std::snprintf(q1, sizeof(q1), "%.2e", r.ceres_difference_q1);
  std::snprintf(scale, sizeof(scale), "%.3f", r.coefficient_scale);
  std::printf(
      "\nCeres cross-check (dense QR), paper noise, seed %llu, scaled monomial "
      "coefficients (largest %s)\n",
      static_cast<unsigned long long>(r.seed), scale);
  PrintRow("max |a_orthonormal - a_ceres|, q = 0", q0, "");
  PrintRow("max |a_orthonormal - a_ceres|, q = 1 prior", q1,
           r.ceres_converged ? "" : "(Ceres did not converge)");
  std::printf("\nWhat the differences mean: docs/paper-reproduction.md\n");
}

}  // namespace

Command AddPaperCommand(CLI::App& app) {
  auto args = std::make_shared<PaperArgs>();
  CLI::App* sub = app.add_subcommand(
      "paper",
      "Reproduce the worked example of Sizov's paper: the 1-D orthonormal polynomials, the "
      "gamma rows of the tensor and inverse bases, and the errors before and after "
      "calibration, for one seed and as a Monte Carlo, with the Ceres cross-check.");
  sub->add_flag("--json", args->json, "Print every number as JSON on stdout instead of a table");
  sub->add_option("--seeds", args->seeds, "Monte Carlo trials (seeds)")
      ->check(CLI::Range(1, 1000000))
      ->capture_default_str();
  sub->add_option("--seed", args->seed, "First seed; the single-seed columns use this one")
      ->capture_default_str()
      ->check(IntegerIn(0, 1LL << 62));
  Command command;
  sub->footer(
      "Examples:\n"
      "  orthocal paper                 # the paper's worked example: fits, tables and the Ceres "
      "cross-check\n"
      "  orthocal paper --seeds 200 --json");
  command.app = sub;
  command.run = [args]() {
    const paper::Reproduction r = paper::Reproduce(args->seeds, args->seed);
    if (args->json) {
      std::cout << ReproductionJson(r, args->seeds).dump(2) << "\n";
    } else {
      PrintTable(r, args->seeds);
    }
    return kExitOk;
  };
  return command;
}

}  // namespace orthocal::cli
