// compare as a user runs it, on testdata/demo: the JSON contract, the text table, the report,
// and bad input.
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <set>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "cli/cli_runner.h"

namespace {

namespace fs = std::filesystem;
using ::orthocal::testing::RunOrthocal;
using ::testing::HasSubstr;

const std::string kManifest = std::string(ORTHOCAL_SOURCE_DIR) + "/testdata/demo/manifest.json";

TEST(CompareCommand, JsonRowsCarryTheContractFieldsAndTheReportIsWritten) {
  const fs::path dir = fs::path(::testing::TempDir()) / ("compare_" + std::to_string(getpid()));
  fs::remove_all(dir);
  const auto r =
      RunOrthocal("compare " + kManifest + " --json --report " + (dir / "report").string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j.at("format"), "orthocal-comparison");
  EXPECT_EQ(j.at("folds"), 5);
  std::set<std::string> methods;
  for (const auto& row : j.at("rows")) {
    for (const char* key :
         {"method", "kind", "params", "fit_rms", "heldout_rms", "heldout_max", "fit_ms"}) {
      EXPECT_TRUE(row.contains(key)) << key << " missing in " << row.dump();
    }
    const std::string kind = row.at("kind");
    EXPECT_TRUE(kind == "geometry" || kind == "photometry") << kind;
    methods.insert(row.at("method").get<std::string>());
    if (!row.contains("error")) {
      EXPECT_TRUE(row.at("heldout_rms").is_number()) << row.dump();
      EXPECT_GT(row.at("heldout_points").get<int>(), 0) << row.dump();
    }
  }
  for (const char* m : {"orthocal", "orthocal-rejecting", "ceres", "ceres-cauchy", "opencv-5",
                        "opencv-rational-8", "opencv-thinprism-12", "opencv-fisheye-4",
                        "flat-field", "opencv-debevec", "opencv-robertson"}) {
    EXPECT_EQ(methods.count(m), 1u) << m;
  }
  // The demo's response is gamma 2.2: orthocal recovers held-out levels better than flat-field
  // division.
  double orthocal = 0, flat = 0;
  for (const auto& row : j.at("rows")) {
    if (row.at("kind") != "photometry" || row.contains("error")) continue;
    if (row.at("method") == "orthocal") orthocal = row.at("heldout_rms");
    if (row.at("method") == "flat-field") flat = row.at("heldout_rms");
  }
  EXPECT_GT(flat, 0);
  EXPECT_LT(orthocal, flat);
  const std::string html =
      orthocal::testing::ReadWholeFile((dir / "report" / "index.html").string());
  EXPECT_THAT(html, HasSubstr("opencv-thinprism-12"));
  EXPECT_THAT(html, HasSubstr("flat-field"));
  fs::remove_all(dir);
}

TEST(CompareCommand, TextTableNamesEveryMethod) {
  const auto r = RunOrthocal("compare " + kManifest + " --only geometry --folds 3");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("3-fold by tag"));
  EXPECT_THAT(r.out, HasSubstr("orthocal "));
  EXPECT_THAT(r.out, HasSubstr("opencv-5 "));
  EXPECT_THAT(r.out, HasSubstr("best held-out geometry"));
}

TEST(CompareCommand, BadInputGetsOneLineAndExitCode2) {
  for (const std::string& args :
       {"compare " + kManifest + " --folds 1", "compare " + kManifest + " --only lenses",
        std::string("compare /nonexistent/manifest.json"),
        "compare " + kManifest + " --degrees 4,4"}) {
    const auto r = RunOrthocal(args);
    EXPECT_EQ(r.exit_code, 2) << args;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << args << ": " << r.err;
  }
  EXPECT_EQ(RunOrthocal("compare --help").exit_code, 0);
}

// One view of a chessboard is no plane calibration (that needs an aprilgrid) and no camera
// calibration (that needs several views): refused with the reason.
TEST(CompareCommand, CalibrateRefusesOneChessboardView) {
  const fs::path path =
      fs::path(::testing::TempDir()) / ("multi_" + std::to_string(getpid()) + ".json");
  std::ofstream(path)
      << R"({"target": {"type": "chessboard", "cols": 9, "rows": 6, "square": 0.025}, "poses": "multi",
    "captures": [{"image": ")"
      << ORTHOCAL_SOURCE_DIR << R"(/testdata/demo/captures/level_1_1.png"}]})";
  const auto r = RunOrthocal("calibrate " + path.string() + " -o " + path.string() + ".calib.json");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("chessboard"));
  fs::remove(path);
}

}  // namespace
