// calibrate, undistort and map as a user runs them, on testdata/demo.
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <sstream>
#include <string>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "cli/cli_runner.h"
#include "orthocal/io/atomic_file.h"
#include "orthocal/io/csv.h"

namespace {

namespace fs = std::filesystem;
using ::orthocal::testing::RunOrthocal;
using ::testing::HasSubstr;
using ::testing::Not;

const std::string kDemo = std::string(ORTHOCAL_SOURCE_DIR) + "/testdata/demo";
const std::string kManifest = kDemo + "/manifest.json";

// One calibration for the suite.
class Commands : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new fs::path(fs::path(::testing::TempDir()) /
                        ("calibrate_command_" + std::to_string(getpid())));
    fs::remove_all(*dir_);
    calib_ = new std::string((*dir_ / "calib.json").string());
    first_ = new orthocal::testing::RunResult(RunOrthocal(
        "calibrate " + kManifest + " -o " + *calib_ + " --report " + (*dir_ / "report").string()));
  }
  static void TearDownTestSuite() {
    fs::remove_all(*dir_);
    delete first_;
    delete calib_;
    delete dir_;
  }
  static fs::path* dir_;
  static std::string* calib_;
  static orthocal::testing::RunResult* first_;
};
fs::path* Commands::dir_ = nullptr;
std::string* Commands::calib_ = nullptr;
orthocal::testing::RunResult* Commands::first_ = nullptr;

TEST_F(Commands, CalibrateWritesTheFileTheReportAndASummary) {
  ASSERT_EQ(first_->exit_code, 0) << first_->err;
  EXPECT_THAT(first_->out, HasSubstr("144 corner points"));
  EXPECT_THAT(first_->out, HasSubstr("wrote " + *calib_));
  EXPECT_THAT(first_->out, HasSubstr("index.html"));
  const auto j = nlohmann::json::parse(orthocal::io::ReadFile(*calib_));
  EXPECT_EQ(j["format"], "orthocal-calibration");
  EXPECT_EQ(j["forward"]["components"].size(), 3u);
  EXPECT_EQ(j["inverse"]["components"].size(), 3u);
  for (const char* f :
       {"index.html", "distortion.png", "residuals.png", "vignetting.png", "degrees.png"}) {
    EXPECT_TRUE(fs::exists(*dir_ / "report" / f)) << f;
  }
  // The same inputs give a byte-identical file.
  const std::string again = (*dir_ / "again.json").string();
  ASSERT_EQ(RunOrthocal("calibrate " + kManifest + " -o " + again).exit_code, 0);
  EXPECT_EQ(orthocal::io::ReadFile(again), orthocal::io::ReadFile(*calib_));
}

TEST_F(Commands, CalibrateJsonSummaryNamesEveryFigure) {
  const auto r =
      RunOrthocal("calibrate " + kManifest + " -o " + (*dir_ / "j.json").string() + " --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["points"], 144);
  EXPECT_EQ(j["levels"].size(), 3u);
  EXPECT_EQ(j["cycles"], 2);
  for (const auto& c : j["forward"]) {
    EXPECT_TRUE(c.contains("rms") && c.contains("loo_rms") && c.contains("unit") &&
                c.contains("degrees"));
  }
  EXPECT_EQ(j["forward"][0]["unit"], "px");
  EXPECT_EQ(j["forward"][2]["unit"], "DN");
  EXPECT_EQ(j["tags_per_image"].size(), 6u);
  EXPECT_TRUE(j["timings_ms"].contains("fit"));
}

TEST_F(Commands, BadRequestsAreOneLineAndExitTwo) {
  const std::string out = (*dir_ / "bad.json").string();
  for (const std::string& args :
       {"calibrate " + kManifest + " -o " + out + " --degrees 4,4",
        "calibrate " + kManifest + " -o " + out + " --degrees 30,4,0",
        "calibrate " + kManifest + " -o " + out + " --q -1",
        "calibrate " + kManifest + " -o " + kManifest,
        "undistort " + kManifest + " " + kDemo + "/captures/level_1_1.png -o " + out + ".png",
        "undistort " + *calib_ + " " + kDemo + "/nothing.png -o " + out + ".png",
        "undistort " + *calib_ + " " + kDemo +
            "/captures/level_1_1.png -o x.png --geometry fisheye",
        "map " + *calib_ + " --forward " + kManifest + " -o " + out + ".csv"}) {
    const auto r = RunOrthocal(args);
    EXPECT_EQ(r.exit_code, 2) << args << "\n" << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << args << "\n" << r.err;
  }
  EXPECT_FALSE(fs::exists(out));
  // Degrees the lattice cannot support: the reason is given.
  const auto r = RunOrthocal("calibrate " + kManifest + " -o " + out + " --degrees 12,3,0");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("cannot support"));
}

TEST_F(Commands, AFailedRunLeavesTheEarlierOutputAsItWas) {
  const std::string before = orthocal::io::ReadFile(*calib_);
  const auto r = RunOrthocal("calibrate " + kManifest + " -o " + *calib_ + " --degrees 40,1,0");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_EQ(orthocal::io::ReadFile(*calib_), before);
}

TEST_F(Commands, UndistortWritesCameraPlaneAndPhotometricImages) {
  const std::string in = kDemo + "/captures/level_1_1.png";
  const fs::path out = *dir_ / "undistorted";
  auto r = RunOrthocal("undistort " + *calib_ + " " + in + " " + kDemo +
                       "/captures/level_0.5_1.png -o " + out.string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("outside the calibrated board area"));
  const cv::Mat camera =
      cv::imread((out / "level_1_1_undistorted.png").string(), cv::IMREAD_UNCHANGED);
  ASSERT_FALSE(camera.empty());
  EXPECT_EQ(camera.cols, 752);
  EXPECT_TRUE(fs::exists(out / "level_0.5_1_undistorted.png"));
  r = RunOrthocal("undistort " + *calib_ + " " + in + " -o " + (out / "plane.tif").string() +
                  " --geometry plane --scale 500 --photometric");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const cv::Mat plane = cv::imread((out / "plane.tif").string(), cv::IMREAD_UNCHANGED);
  ASSERT_EQ(plane.type(), CV_32FC1);
  EXPECT_THAT(r.out, HasSubstr("px per m"));
  r = RunOrthocal("undistort " + *calib_ + " " + in + " -o " + (out / "photo.png").string() +
                  " --geometry none --photometric");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(cv::imread((out / "photo.png").string(), cv::IMREAD_UNCHANGED).type(), CV_16UC1);
  EXPECT_THAT(r.out, HasSubstr("65535 = the top calibrated level"));
}

TEST_F(Commands, MapRoundTripsThroughTheInverse) {
  const std::string board = (*dir_ / "board.csv").string(),
                    pixels = (*dir_ / "pixels.csv").string();
  orthocal::io::WriteFileAtomically(
      board, "level, board_y ,board_x\n1.0,0.1,0.2\n0.5,0.3,0.05\n0.25,0.45,0.4\n");
  auto r = RunOrthocal("map " + *calib_ + " --forward " + board + " -o " + pixels);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const orthocal::io::CsvTable p = orthocal::io::ReadCsv(pixels);
  ASSERT_EQ(p.header, (std::vector<std::string>{"pixel_x", "pixel_y", "intensity"}));
  ASSERT_EQ(p.rows.size(), 3u);
  const std::string back = (*dir_ / "back.csv").string();
  r = RunOrthocal("map " + *calib_ + " --inverse " + pixels + " -o " + back);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.out, Not(HasSubstr("warning")));
  const orthocal::io::CsvTable b = orthocal::io::ReadCsv(back);
  ASSERT_EQ(b.header, (std::vector<std::string>{"board_x", "board_y", "level"}));
  const double expected[3][3] = {{0.2, 0.1, 1.0}, {0.05, 0.3, 0.5}, {0.4, 0.45, 0.25}};
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(b.rows[i][0], expected[i][0], 1e-4);  // 0.1 mm on the board
    EXPECT_NEAR(b.rows[i][1], expected[i][1], 1e-4);
    EXPECT_NEAR(b.rows[i][2], expected[i][2], 0.005 * expected[i][2] + 1e-3);
  }
  // A pixel far from the board is mapped, and the output says it was extrapolated.
  orthocal::io::WriteFileAtomically(pixels, "pixel_x,pixel_y,intensity\n5,5,120\n");
  r = RunOrthocal("map " + *calib_ + " --inverse " + pixels + " -o " + back);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("1 points lie outside the calibrated domain"));
  // A missing column is named.
  orthocal::io::WriteFileAtomically(board, "board_x,board_y\n0.1,0.1\n");
  r = RunOrthocal("map " + *calib_ + " --forward " + board + " -o " + pixels);
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("level"));
}

// docs/formats.md's numpy recipe for the plane model, run on this calibration of the demo: it
// prints what its "# prints" comments say, and what orthocal map computes.
TEST_F(Commands, TheNumpyRecipeOfTheFormatsDocPrintsWhatItSays) {
  if (std::system("/usr/bin/python3 -c 'import numpy' > /dev/null 2>&1") != 0) {
    GTEST_SKIP() << "python3-numpy is not installed: the recipe cannot be run";
  }
  const std::string doc =
      orthocal::testing::ReadWholeFile(std::string(ORTHOCAL_SOURCE_DIR) + "/docs/formats.md");
  const size_t at = doc.find("Python with numpy, evaluating every point of an array at once");
  ASSERT_NE(at, std::string::npos);
  const size_t begin = doc.find("```python\n", at) + 10, end = doc.find("```", begin);
  const std::string recipe = doc.substr(begin, end - begin);
  orthocal::io::WriteFileAtomically((*dir_ / "recipe.py").string(), recipe);
  const std::string out = (*dir_ / "recipe.out").string();
  ASSERT_EQ(
      std::system(("cd " + dir_->string() + " && /usr/bin/python3 recipe.py > " + out).c_str()), 0);
  std::vector<std::string> printed, promised;
  {
    std::istringstream f(orthocal::testing::ReadWholeFile(out)), r(recipe);
    for (std::string line; std::getline(f, line);) printed.push_back(line);
    for (std::string line; std::getline(r, line);) {
      const size_t p = line.find("# prints ");
      if (p != std::string::npos) promised.push_back(line.substr(p + 9));
    }
  }
  ASSERT_EQ(promised.size(), 2u);
  EXPECT_EQ(printed, promised);
  // orthocal map at the same board point.
  const std::string board = (*dir_ / "recipe_board.csv").string(),
                    pixels = (*dir_ / "recipe_pixels.csv").string();
  orthocal::io::WriteFileAtomically(board, "board_x,board_y,level\n0.2,0.1,1.0\n");
  ASSERT_EQ(RunOrthocal("map " + *calib_ + " --forward " + board + " -o " + pixels).exit_code, 0);
  const orthocal::io::CsvTable p = orthocal::io::ReadCsv(pixels);
  char line[96];
  std::snprintf(line, sizeof line, "%.4f %.4f %.4f", p.rows[0][0], p.rows[0][1], p.rows[0][2]);
  EXPECT_EQ(printed[0], line);
}

// Every command has --help with a worked example.
TEST(CommandHelp, EveryCommandHasHelpWithAnExample) {
  for (const char* c : {"paper", "target", "simulate", "detect", "calibrate", "undistort", "map",
                        "compare", "export", "init"}) {
    const auto r = RunOrthocal(std::string(c) + " --help");
    EXPECT_EQ(r.exit_code, 0) << c;
    EXPECT_THAT(r.out, HasSubstr("Usage")) << c;
    EXPECT_THAT(r.out, HasSubstr("Example")) << c;
    EXPECT_THAT(r.out, HasSubstr("  orthocal " + std::string(c) + " ")) << c;
  }
}

}  // namespace
