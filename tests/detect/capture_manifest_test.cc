#include "orthocal/detect/capture_manifest.h"

#include <filesystem>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "orthocal/io/atomic_file.h"
#include "orthocal/io/image_io.h"
#include "test_support.h"

namespace orthocal::detect {
namespace {

namespace fs = std::filesystem;
using ::orthocal::testing::ErrorOf;
using ::testing::HasSubstr;

TEST(CaptureManifest, ReadsTheDemoSet) {
  const CaptureManifest m = LoadManifest(std::string(ORTHOCAL_SOURCE_DIR) + "/testdata/demo/manifest.json");
  ASSERT_EQ(m.captures.size(), 6u);
  EXPECT_EQ(m.captures[0].level, 0.25);
  EXPECT_TRUE(m.levels_given);
  EXPECT_EQ(m.target.rows, 6);
  ASSERT_NE(m.FlatAt(0.5), nullptr);
  EXPECT_NE(m.FlatAt(0.0), nullptr);  // the dark frame
  EXPECT_EQ(m.FlatAt(0.75), nullptr);
  EXPECT_TRUE(fs::exists(m.captures[0].path));
  const cv::Mat image = io::ReadGrayImage(m.captures[0].path);
  EXPECT_EQ(image.type(), CV_8UC1);
  EXPECT_EQ(io::FullScale(image), 255.0);
}

TEST(CaptureManifest, RejectionsNameTheProblem) {
  const fs::path dir = fs::path(::testing::TempDir()) / "manifest_test";
  fs::create_directories(dir);
  auto error = [&](const std::string& text) {
    const std::string path = (dir / "m.json").string();
    io::WriteFileAtomically(path, text);
    return ErrorOf([&] { LoadManifest(path); });
  };
  const std::string target = R"("target": {"rows": 2, "cols": 2, "tag_size": 0.1, "tag_spacing": 0.3})";
  EXPECT_THAT(error("{" + target + R"(, "captures": [{"image": "a.png", "level": 1}, {"image": "b.png"}]})"),
              HasSubstr("some captures have a level and some do not"));
  EXPECT_THAT(error("{" + target + R"(, "captures": []})"), HasSubstr("at least one image"));
  EXPECT_THAT(error("{" + target + R"(, "captures": [{"level": 1}]})"), HasSubstr("captures[0] needs an \"image\""));
  EXPECT_THAT(error("{" + target + R"(, "captures": [{"image": "a.png", "level": -2}]})"),
              HasSubstr("captures[0].level must be a finite number >= 0"));
  EXPECT_THAT(error(R"({"captures": [{"image": "a.png"}]})"), HasSubstr("missing 'target'"));
  EXPECT_THAT(error("{"), HasSubstr("not valid JSON"));
  // A single-level set may omit the level: it is 1.
  const std::string path = (dir / "single.json").string();
  io::WriteFileAtomically(path, "{" + target + R"(, "captures": [{"image": "a.png"}]})");
  const CaptureManifest m = LoadManifest(path);
  EXPECT_FALSE(m.levels_given);
  EXPECT_EQ(m.captures[0].level, 1.0);
  EXPECT_THAT(ErrorOf([&] { io::ReadGrayImage((dir / "a.png").string()); }), HasSubstr("no such image"));
  io::WriteFileAtomically((dir / "bad.png").string(), "not a png");
  EXPECT_THAT(ErrorOf([&] { io::ReadGrayImage((dir / "bad.png").string()); }), HasSubstr("cannot be read as an image"));
}

}  // namespace
}  // namespace orthocal::detect
