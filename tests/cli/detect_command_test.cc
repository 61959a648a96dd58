#include <filesystem>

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
