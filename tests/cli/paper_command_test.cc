// The orthocal binary, run as a user runs it.
#include <algorithm>
#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "cli/cli_runner.h"

namespace {

using ::orthocal::testing::RunOrthocal;
using ::orthocal::testing::RunResult;
using ::testing::HasSubstr;

TEST(PaperCommand, JsonCarriesEveryNumber) {
  const RunResult r = RunOrthocal("paper --json --seeds 30 --seed 4");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json j = nlohmann::json::parse(r.out);
  EXPECT_NEAR(j["v"]["x1"][1]["coefficients"][1].get<double>(), 1.414, 5e-4);
  EXPECT_NEAR(j["v"]["x1"][2]["coefficients"][0].get<double>(), -1.195, 5e-4);
  EXPECT_NEAR(j["v"]["x3"][1]["coefficients"][0].get<double>(), -1.225, 5e-4);
  EXPECT_NEAR(j["gamma_16"]["gamma_16_1"].get<double>(), 2.070, 5e-4);
  EXPECT_NEAR(j["inverse_gamma_16"]["on_true_y"]["gamma_16_1"].get<double>(), 2.009, 5e-4);
  EXPECT_TRUE(j["inverse_gamma_16"]["on_estimated_y_seed"].contains("gamma_16_0"));
  EXPECT_NEAR(j["original_distortion"]["coordinate_max"].get<double>(), 0.496, 1e-12);
  EXPECT_NEAR(j["original_distortion"]["brightness_max"].get<double>(), 0.360, 1e-12);
  EXPECT_EQ(j["seed"].get<int>(), 4);
  ASSERT_EQ(j["scenarios"].size(), 5u);
  for (const auto& s : j["scenarios"]) {
    for (const char* key :
         {"forward_coefficient_error_max", "residual_coordinate_max", "residual_brightness_max"}) {
      EXPECT_TRUE(s["single_seed"].contains(key)) << key;
      EXPECT_TRUE(s["monte_carlo"][key].contains("median")) << key;
      EXPECT_TRUE(s["monte_carlo"][key].contains("paper_bound")) << key;
    }
  }
  EXPECT_EQ(j["scenarios"][0]["monte_carlo"]["trials"].get<int>(), 30);
  EXPECT_EQ(j["scenarios"][0]["q"].get<double>(), 1.0);
  EXPECT_NEAR(j["scenarios"][0]["sigma2"].get<double>(), 0.0016, 1e-15);
  EXPECT_LT(j["ceres_crosscheck"]["max_abs_difference_q0"].get<double>(), 1e-9);
  EXPECT_LT(j["ceres_crosscheck"]["max_abs_difference_q1_prior"].get<double>(), 1e-9);
  EXPECT_TRUE(r.err.empty()) << r.err;
}

TEST(PaperCommand, OutputIsByteIdenticalAcrossRuns) {
  const RunResult a = RunOrthocal("paper --json --seeds 25");
  const RunResult b = RunOrthocal("paper --json --seeds 25");
  ASSERT_EQ(a.exit_code, 0);
  EXPECT_EQ(a.out, b.out);
}

TEST(PaperCommand, TableShowsOursBesideThePaper) {
  const RunResult r = RunOrthocal("paper --seeds 20");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("-1.195 + 2.390*x1^2"));
  EXPECT_THAT(r.out, HasSubstr("0.000 ; 2.070"));
  EXPECT_THAT(r.out, HasSubstr("0.000 ; 2.009"));
  EXPECT_THAT(r.out, HasSubstr("0.496"));
  EXPECT_THAT(r.out, HasSubstr("Ceres cross-check"));
}

TEST(PaperCommand, BadUsageIsOneLineAndExitTwo) {
  for (const char* args :
       {"paper --seeds 0", "paper --seeds many", "paper --frobnicate", "", "no-such-command"}) {
    const RunResult r = RunOrthocal(args);
    EXPECT_EQ(r.exit_code, 2) << args;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << args << ": " << r.err;
    EXPECT_THAT(r.err, HasSubstr("--help")) << args;
  }
  EXPECT_THAT(RunOrthocal("paper --seeds 0").err, HasSubstr("--seeds"));
}

TEST(PaperCommand, HelpExitsZero) {
  const RunResult r = RunOrthocal("paper --help");
  EXPECT_EQ(r.exit_code, 0);
  EXPECT_THAT(r.out, HasSubstr("--seeds"));
  EXPECT_EQ(RunOrthocal("--help").exit_code, 0);
}

}  // namespace
