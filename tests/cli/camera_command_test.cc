// The camera path of calibrate and compare as a user runs it: simulated corners of many views
// (simulate --corners), calibrated from the corners CSV, compared by view; and bad requests.
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "cli/cli_runner.h"
#include "support/brown_scene.h"

namespace {

namespace fs = std::filesystem;
using ::orthocal::testing::ReadWholeFile;
using ::orthocal::testing::RunOrthocal;
using ::testing::HasSubstr;

class CameraCommands : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ =
        new fs::path(fs::path(::testing::TempDir()) / ("camera_cli_" + std::to_string(getpid())));
    fs::remove_all(*dir_);
    fs::create_directories(*dir_);
    std::ofstream(*dir_ / "scene.json") << orthocal::BrownSceneJson(10, 202);
    const auto r = RunOrthocal("simulate " + (*dir_ / "scene.json").string() + " -o " +
                               (*dir_ / "sim").string() + " --corners 0.05 --no-images");
    ASSERT_EQ(r.exit_code, 0) << r.err;
  }
  static void TearDownTestSuite() {
    fs::remove_all(*dir_);
    delete dir_;
  }
  static std::string Corners() { return (*dir_ / "sim" / "corners.csv").string(); }
  static fs::path* dir_;
};
fs::path* CameraCommands::dir_ = nullptr;

TEST_F(CameraCommands, SimulateWritesOnlyTheCornersWhenAsked) {
  EXPECT_TRUE(fs::exists(Corners()));
  EXPECT_FALSE(fs::exists(*dir_ / "sim" / "captures"));
  EXPECT_THAT(ReadWholeFile(Corners()),
              HasSubstr("image,pose,level,tag_id,corner,board_x,board_y,board_z,pixel_x,pixel_y"));
}

TEST_F(CameraCommands, CalibrateFitsTheCameraModelAndSaysWhatItWroteWhere) {
  const std::string calib = (*dir_ / "calib.json").string(), report = (*dir_ / "report").string();
  const auto r = RunOrthocal("calibrate " + Corners() + " --image-size 800x600 -o " + calib +
                             " --json --report " + report);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json s = nlohmann::json::parse(r.out);
  EXPECT_EQ(s.at("model"), "camera");
  EXPECT_EQ(s.at("calibration"), calib);
  EXPECT_EQ(s.at("views"), 10);
  EXPECT_EQ(s.at("core"), "pinhole");
  for (const char* key : {"rms", "view_cv_rms", "noise_sigma_px", "coverage", "round_trip",
                          "per_view", "principal_point", "projection_uncertainty"}) {
    EXPECT_TRUE(s.contains(key)) << key;
  }
  // The simulator's camera: its focal lengths and principal point, to a fraction of a pixel.
  EXPECT_NEAR(s.at("pinhole_at_axis").at("fx").get<double>(), 380.0, 0.5);
  EXPECT_NEAR(s.at("pinhole_at_axis").at("fy").get<double>(), 381.5, 0.5);
  EXPECT_NEAR(s.at("principal_point")[0].get<double>(), 402.3, 0.5);
  EXPECT_NEAR(s.at("principal_point")[1].get<double>(), 297.1, 0.5);
  EXPECT_NEAR(s.at("rms").get<double>(), 0.05 * std::sqrt(2.0), 0.015);
  const nlohmann::json file = nlohmann::json::parse(ReadWholeFile(calib));
  EXPECT_EQ(file.at("version"), 2);
  EXPECT_EQ(file.at("model"), "camera");
  EXPECT_EQ(file.at("core").at("projection"), "pinhole");
  EXPECT_EQ(file.at("views").size(), 10u);
  for (const char* f : {"index.html", "views.png", "distortion.png", "degrees.png", "coverage.png",
                        "worst_views.png"}) {
    EXPECT_TRUE(fs::exists(fs::path(report) / f)) << f;
  }
  // The text form names the files too.
  const auto text = RunOrthocal("calibrate " + Corners() + " --image-size 800x600 -o " + calib);
  ASSERT_EQ(text.exit_code, 0) << text.err;
  EXPECT_THAT(text.out + text.err, HasSubstr(calib));
  EXPECT_THAT(text.out, HasSubstr("pinhole core"));
}

TEST_F(CameraCommands, BadCameraRequestsAreOneLineAndExitTwo) {
  const std::string out = (*dir_ / "bad.json").string();
  const std::pair<std::string, std::string> cases[] = {
      {"calibrate " + Corners() + " -o " + out, "--image-size"},
      {"calibrate " + Corners() + " --image-size 800 -o " + out, "--image-size"},
      {"calibrate " + Corners() + " --image-size 800x600 --core fisheye -o " + out, "--core"},
      {"calibrate " + Corners() + " --image-size 800x600 --init magic -o " + out, "--init"},
      {"calibrate " + Corners() + " --image-size 800x600 --degrees 18 -o " + out, "degree 18"},
      {"calibrate " + Corners() + " --image-size 800x600 --degrees 19 -o " + out,
       "degree 19 has 210 terms"},
      {"compare " + Corners() + " --image-size 800x600 --degrees x", "--degrees"},
  };
  for (const auto& [args, what] : cases) {
    const auto r = RunOrthocal(args);
    EXPECT_EQ(r.exit_code, 2) << args;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << args << ": " << r.err;
    EXPECT_THAT(r.err, HasSubstr(what)) << args;
  }
  EXPECT_FALSE(fs::exists(out));
}

TEST_F(CameraCommands, CompareFoldsByViewAndScoresEveryMethod) {
  const auto r = RunOrthocal("compare " + Corners() +
                             " --image-size 800x600 --only geometry --folds 2 --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j.at("folds"), 2);
  EXPECT_EQ(j.at("views"), 10);
  std::set<std::string> methods;
  for (const auto& row : j.at("rows")) {
    const std::string m = row.at("method");
    methods.insert(m);
    if (m == "orthocal" || m == "ceres-joint" || m == "opencv-5" || m == "opencv-rational-8") {
      ASSERT_FALSE(row.contains("error")) << row.dump();
      // Held out at the noise: two components of 0.05 px, a little more for the poses.
      EXPECT_GT(row.at("heldout_rms").get<double>(), 0.06) << m;
      EXPECT_LT(row.at("heldout_rms").get<double>(), 0.10) << m;
    }
  }
  for (const char* m : {"orthocal", "ceres-joint", "opencv-5", "opencv-rational-8",
                        "opencv-thinprism-12", "opencv-fisheye-4"}) {
    EXPECT_EQ(methods.count(m), 1u) << m;
  }
  if (methods.count("mrcal-splined") == 0) {
    std::printf(
        "mrcal is not installed (python3-mrcal): its rows were left out, as they should be\n");
  }
}

// docs/formats.md's numpy recipe for a camera model, run on the wide_brown_30 calibration the
// docs describe: it prints what its "# prints" comments say, and what orthocal map computes.
TEST_F(CameraCommands, TheNumpyRecipeOfTheFormatsDocPrintsWhatItSays) {
  if (std::system("/usr/bin/python3 -c 'import numpy' > /dev/null 2>&1") != 0) {
    GTEST_SKIP() << "python3-numpy is not installed: the recipe cannot be run";
  }
  const fs::path wide = *dir_ / "wide";
  const std::string scene =
      std::string(ORTHOCAL_SOURCE_DIR) + "/testdata/scenes/wide_brown_30.json";
  ASSERT_EQ(
      RunOrthocal("simulate " + scene + " -o " + wide.string() + " --corners 0.03 --no-images")
          .exit_code,
      0);
  const auto cal = RunOrthocal("calibrate " + (wide / "corners.csv").string() +
                               " --image-size 960x720 -o " + (wide / "calib.json").string());
  ASSERT_EQ(cal.exit_code, 0) << cal.err;
  // The recipe: the python block after "Projecting camera-frame points by hand".
  const std::string doc = ReadWholeFile(std::string(ORTHOCAL_SOURCE_DIR) + "/docs/formats.md");
  const size_t at = doc.find("Projecting camera-frame points by hand");
  ASSERT_NE(at, std::string::npos);
  const size_t begin = doc.find("```python\n", at) + 10, end = doc.find("```", begin);
  const std::string recipe = doc.substr(begin, end - begin);
  std::ofstream(wide / "recipe.py") << recipe;
  const std::string out = (wide / "recipe.out").string();
  ASSERT_EQ(
      std::system(("cd " + wide.string() + " && /usr/bin/python3 recipe.py > " + out).c_str()), 0);
  std::vector<std::string> printed, promised;
  {
    std::ifstream f(out);
    for (std::string line; std::getline(f, line);) printed.push_back(line);
    std::istringstream r(recipe);
    for (std::string line; std::getline(r, line);) {
      const size_t p = line.find("# prints ");
      if (p != std::string::npos) promised.push_back(line.substr(p + 9));
    }
  }
  ASSERT_EQ(promised.size(), 2u);
  EXPECT_EQ(printed, promised);
  // orthocal map on the same point and pixel.
  std::ofstream(wide / "p.csv") << "x,y,z\n0.10,-0.05,0.30\n";
  std::ofstream(wide / "q.csv") << "pixel_x,pixel_y\n100,650\n";
  ASSERT_EQ(RunOrthocal("map " + (wide / "calib.json").string() + " --project " +
                        (wide / "p.csv").string() + " -o " + (wide / "pp.csv").string())
                .exit_code,
            0);
  ASSERT_EQ(RunOrthocal("map " + (wide / "calib.json").string() + " --unproject " +
                        (wide / "q.csv").string() + " -o " + (wide / "qq.csv").string())
                .exit_code,
            0);
  auto second_line = [](const fs::path& p) {
    std::ifstream f(p);
    std::string header, line;
    std::getline(f, header);
    std::getline(f, line);
    std::vector<double> v;
    std::istringstream s(line);
    for (std::string field; std::getline(s, field, ',');) v.push_back(std::stod(field));
    return v;
  };
  const std::vector<double> pixel = second_line(wide / "pp.csv"),
                            ray = second_line(wide / "qq.csv");
  double a = 0, b = 0, x = 0, y = 0, z = 0;
  ASSERT_EQ(std::sscanf(printed[0].c_str(), "%lf %lf", &a, &b), 2);
  ASSERT_EQ(std::sscanf(printed[1].c_str(), "%lf %lf %lf", &x, &y, &z), 3);
  EXPECT_NEAR(pixel[0], a, 5e-5);
  EXPECT_NEAR(pixel[1], b, 5e-5);
  EXPECT_NEAR(ray[0], x, 5e-7);
  EXPECT_NEAR(ray[1], y, 5e-7);
  EXPECT_NEAR(ray[2], z, 5e-7);
  EXPECT_EQ(ray[3], 1.0);  // covered
}

// map --unproject then --project, through the CSV files, over a grid of the frame.
TEST_F(CameraCommands, UnprojectThenProjectReturnsToThePixel) {
  const std::string calib = (*dir_ / "roundtrip_calib.json").string();
  ASSERT_EQ(RunOrthocal("calibrate " + Corners() + " --image-size 800x600 -o " + calib).exit_code,
            0);
  {
    std::ofstream f(*dir_ / "grid.csv");
    f << "pixel_x,pixel_y\n";
    for (int y = 4; y < 600; y += 16) {
      for (int x = 4; x < 800; x += 16) f << x << "," << y << "\n";
    }
  }
  const auto u = RunOrthocal("map " + calib + " --unproject " + (*dir_ / "grid.csv").string() +
                             " -o " + (*dir_ / "rays.csv").string());
  ASSERT_EQ(u.exit_code, 0) << u.err;
  // The covered rays as points for --project (the same columns renamed), with their pixels.
  std::ifstream grid(*dir_ / "grid.csv"), rays(*dir_ / "rays.csv");
  std::ofstream points(*dir_ / "points.csv");
  std::string line, g;
  std::getline(grid, line);
  std::getline(rays, line);
  EXPECT_EQ(line, "ray_x,ray_y,ray_z,covered");
  points << "x,y,z\n";
  std::vector<std::pair<double, double>> pixels;
  int total = 0;
  while (std::getline(grid, g) && std::getline(rays, line)) {
    ++total;
    if (line.substr(line.rfind(',') + 1) != "1") continue;
    double gx = 0, gy = 0;
    ASSERT_EQ(std::sscanf(g.c_str(), "%lf,%lf", &gx, &gy), 2);
    pixels.emplace_back(gx, gy);
    points << line.substr(0, line.rfind(',')) << "\n";
  }
  points.close();
  const auto p = RunOrthocal("map " + calib + " --project " + (*dir_ / "points.csv").string() +
                             " -o " + (*dir_ / "back.csv").string());
  ASSERT_EQ(p.exit_code, 0) << p.err;
  std::ifstream back(*dir_ / "back.csv");
  std::getline(back, line);
  double worst = 0;
  const int covered = static_cast<int>(pixels.size());
  for (const auto& [gx, gy] : pixels) {
    ASSERT_TRUE(std::getline(back, line));
    double bx = 0, by = 0;
    ASSERT_EQ(std::sscanf(line.c_str(), "%lf,%lf", &bx, &by), 2) << line;
    worst = std::max(worst, std::hypot(bx - gx, by - gy));
  }
  EXPECT_EQ(total, 50 * 38);
  EXPECT_GT(covered, total / 3);  // ten views cover 43 % of the frame
  EXPECT_LT(worst, 0.01);
}

// undistort with a camera model: a pinhole image of the whole frame, the coverage mask, and
// the camera options refused one line at a time where they do not apply.
TEST_F(CameraCommands, UndistortGivesAPinholeImageOfTheWholeFrame) {
  const std::string calib = (*dir_ / "undistort_calib.json").string();
  ASSERT_EQ(RunOrthocal("calibrate " + Corners() + " --image-size 800x600 -o " + calib).exit_code,
            0);
  const fs::path image = *dir_ / "frame.pgm";
  {
    std::ofstream f(image, std::ios::binary);
    f << "P5\n800 600\n255\n";
    for (int y = 0; y < 600; ++y) {
      for (int x = 0; x < 800; ++x) f.put(static_cast<char>(((x / 40 + y / 40) % 2) ? 200 : 60));
    }
  }
  const std::string out = (*dir_ / "pinhole.png").string(), mask = (*dir_ / "covered.png").string();
  const auto r = RunOrthocal("undistort " + calib + " " + image.string() + " -o " + out +
                             " --alpha 0.5 --mask " + mask);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(fs::exists(out));
  EXPECT_TRUE(fs::exists(mask));
  EXPECT_THAT(r.out, HasSubstr("to a pinhole camera 800x600, alpha 0.5"));
  EXPECT_THAT(r.out, HasSubstr("new camera matrix: fx"));
  EXPECT_THAT(r.out, HasSubstr("beyond the views' corners"));
  EXPECT_THAT(r.out, HasSubstr("wrote " + mask));
  std::ofstream(*dir_ / "ab.csv") << "a,b\n1,2\n";
  const std::pair<std::string, std::string> bad[] = {
      {"undistort " + calib + " " + image.string() + " -o " + out + " --alpha 2", "--alpha"},
      {"undistort " + calib + " " + image.string() + " -o " + out + " --geometry plane",
       "--geometry plane"},
      {"undistort " + calib + " " + image.string() + " -o " + out + " --photometric",
       "no photometry"},
      {"undistort " + calib + " " + image.string() + " -o " + out + " --size 10", "--size"},
      {"map " + calib + " --forward " + Corners() + " -o " + (*dir_ / "m.csv").string(),
       "--project"},
      {"map " + calib + " --project " + (*dir_ / "ab.csv").string() + " -o " +
           (*dir_ / "m.csv").string(),
       "no column named x"},
  };
  for (const auto& [args, what] : bad) {
    const auto b = RunOrthocal(args);
    EXPECT_EQ(b.exit_code, 2) << args;
    EXPECT_EQ(std::count(b.err.begin(), b.err.end(), '\n'), 1) << args << ": " << b.err;
    EXPECT_THAT(b.err, HasSubstr(what)) << args;
  }
}

}  // namespace
