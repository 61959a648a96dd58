#include <filesystem>
#include <map>
#include <utility>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "cli/cli_runner.h"
#include "orthocal/io/atomic_file.h"

namespace {

namespace fs = std::filesystem;
using ::orthocal::testing::RunOrthocal;
using ::testing::HasSubstr;

const std::string kManifest = std::string(ORTHOCAL_SOURCE_DIR) + "/testdata/demo/manifest.json";

TEST(DetectCommand, WritesTheContractJsonAndOverlays) {
  const fs::path dir = fs::path(::testing::TempDir()) / "detect_command";
  fs::remove_all(dir);
  const std::string out = (dir / "detections.json").string();
  const auto r = RunOrthocal("detect " + kManifest + " -o " + out + " --overlay " +
                             (dir / "overlay").string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("36/36"));
  EXPECT_THAT(r.out, HasSubstr("complete (tensor basis)"));
  EXPECT_THAT(r.out, HasSubstr("wrote " + out));
  const auto j = nlohmann::json::parse(orthocal::io::ReadFile(out));
  EXPECT_EQ(j["images"].size(), 6u);
  EXPECT_EQ(j["images"][0]["tags_detected"].get<int>(), 36);
  EXPECT_TRUE(fs::exists(dir / "overlay/captures/level_1_1_overlay.png"));
  // --json prints the same document.
  const auto again = RunOrthocal("detect " + kManifest + " --json");
  EXPECT_EQ(again.out, orthocal::io::ReadFile(out));
}

// A ChArUco board as a user has it: drawn by `orthocal target`, and a view of it rendered by
// `orthocal simulate` (turned and tilted, through a mild barrel lens) read by `orthocal detect`
// through its manifest: every inner corner within 0.1 px of the truth, by OpenCV's corner id.
TEST(DetectCommand, ReadsAChArUcoBoardByOpenCVsCornerIds) {
  const fs::path dir = fs::path(::testing::TempDir()) / "detect_charuco";
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string spec = R"({"type": "charuco", "squares_x": 7, "squares_y": 5,
    "square": 0.03, "marker": 0.021, "dictionary": "DICT_5X5_100"})";
  orthocal::io::WriteFileAtomically((dir / "charuco.json").string(), spec);
  const auto drawn = RunOrthocal("target " + (dir / "charuco.json").string() + " -o " +
                                 (dir / "board.pdf").string());
  ASSERT_EQ(drawn.exit_code, 0) << drawn.err;
  orthocal::io::WriteFileAtomically((dir / "scene.json").string(), R"({"target": )" + spec + R"(,
    "camera": {"width": 640, "height": 480, "fx": 600, "cx": 320.5, "cy": 240.2,
               "model": "brown_conrady", "k1": -0.1},
    "pose": {"distance": 0.4, "rotation_deg": [15, -20, 25]},
    "levels": [1.0], "response": {"model": "gamma", "gamma": 2.2, "gain": 220, "dark": 6},
    "noise": {"read": 1.0, "electrons_per_dn": 6, "seed": 3}, "blur_sigma": 0.7,
    "supersample": 3})");
  const auto simulated =
      RunOrthocal("simulate " + (dir / "scene.json").string() + " -o " + (dir / "view").string());
  ASSERT_EQ(simulated.exit_code, 0) << simulated.err;
  const auto r = RunOrthocal("detect " + (dir / "view/manifest.json").string() + " --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto truth =
      nlohmann::json::parse(orthocal::io::ReadFile((dir / "view/truth.json").string()));
  std::map<int, std::pair<double, double>> at;
  for (const auto& p : truth["points"]) at[p["tag_id"].get<int>()] = {p["pixel_x"], p["pixel_y"]};
  const auto j = nlohmann::json::parse(r.out);
  const auto& corners = j["images"][0]["corners"];
  EXPECT_GE(corners.size(), 22u);
  for (const auto& c : corners) {
    const int id = c["tag_id"].get<int>();
    // OpenCV's corner id: column id mod 6, row id div 6 from the top; board y up.
    EXPECT_NEAR(c["board_x"].get<double>(), (id % 6 + 1) * 0.03, 1e-12) << id;
    EXPECT_NEAR(c["board_y"].get<double>(), (5 - 1 - id / 6) * 0.03, 1e-12) << id;
    EXPECT_NEAR(c["pixel_x"].get<double>(), at.at(id).first, 0.1) << id;
    EXPECT_NEAR(c["pixel_y"].get<double>(), at.at(id).second, 0.1) << id;
  }
}

TEST(DetectCommand, BadInputIsOneLineAndExitTwo) {
  const fs::path dir = fs::path(::testing::TempDir()) / "detect_bad";
  fs::create_directories(dir);
  const std::string missing_image = (dir / "m.json").string();
  orthocal::io::WriteFileAtomically(missing_image,
                                    R"({"target": {"rows": 2, "cols": 2, "tag_size": 0.1,
      "tag_spacing": 0.3}, "captures": [{"image": "nothere.png"}]})");
  for (const std::string& args :
       {"detect " + missing_image, "detect " + (dir / "absent.json").string(),
        "detect " + kManifest + " -o " + kManifest, std::string("detect")}) {
    const auto r = RunOrthocal(args);
    EXPECT_EQ(r.exit_code, 2) << args;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << args << ": " << r.err;
  }
  EXPECT_THAT(RunOrthocal("detect " + missing_image).err, HasSubstr("nothere.png: no such image"));
}

}  // namespace
