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
  const CaptureManifest m =
      LoadManifest(std::string(ORTHOCAL_SOURCE_DIR) + "/testdata/demo/manifest.json");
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
  const std::string target =
      R"("target": {"rows": 2, "cols": 2, "tag_size": 0.1, "tag_spacing": 0.3})";
  EXPECT_THAT(error("{" + target +
                    R"(, "captures": [{"image": "a.png", "level": 1}, {"image": "b.png"}]})"),
              HasSubstr("some captures have a level and some do not"));
  EXPECT_THAT(error("{" + target + R"(, "captures": []})"), HasSubstr("at least one image"));
  EXPECT_THAT(error("{" + target + R"(, "captures": [{"level": 1}]})"),
              HasSubstr("captures[0] needs an \"image\""));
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
  EXPECT_THAT(ErrorOf([&] { io::ReadGrayImage((dir / "a.png").string()); }),
              HasSubstr("no such image"));
  io::WriteFileAtomically((dir / "bad.png").string(), "not a png");
  EXPECT_THAT(ErrorOf([&] { io::ReadGrayImage((dir / "bad.png").string()); }),
              HasSubstr("not a PNG, JPEG, TIFF, BMP or PGM/PPM image"));
  // A PNG signature with a corrupt body: the header is read, and then the decoder refuses it.
  const char corrupt[] = "\x89PNG\r\n\x1a\n\0\0\0\x0dIHDR\0\0\0\x10\0\0\0\x10\x08\0\0\0\0junk";
  io::WriteFileAtomically((dir / "bad.png").string(), std::string(corrupt, sizeof corrupt - 1));
  EXPECT_THAT(ErrorOf([&] { io::ReadGrayImage((dir / "bad.png").string()); }),
              HasSubstr("cannot be read as an image"));
}

TEST(CaptureManifest, PoseIdsGroupCapturesIntoViews) {
  const fs::path dir = fs::path(::testing::TempDir()) / "manifest_pose_test";
  fs::create_directories(dir);
  const std::string path = (dir / "m.json").string();
  const std::string target =
      R"("target": {"rows": 2, "cols": 2, "tag_size": 0.1, "tag_spacing": 0.3})";
  io::WriteFileAtomically(path, "{" + target + R"(, "captures": [
      {"image": "a1.png", "level": 0.5, "pose": "left"}, {"image": "a2.png", "level": 1, "pose": "left"},
      {"image": "b1.png", "level": 0.5, "pose": 7}, {"image": "b2.png", "level": 1, "pose": 7}],
    "flats": [{"image": "f1.png", "level": 1}, {"image": "f7.png", "level": 1, "pose": 7}]})");
  const CaptureManifest m = LoadManifest(path);
  EXPECT_TRUE(m.multi_pose);
  EXPECT_EQ(m.PoseIds(), (std::vector<std::string>{"left", "7"}));
  EXPECT_EQ(m.captures[2].pose, "7");
  // A flat of the pose serves it; one without a pose serves every other.
  ASSERT_NE(m.FlatAt(1.0, "7"), nullptr);
  EXPECT_EQ(fs::path(m.FlatAt(1.0, "7")->path).filename(), "f7.png");
  EXPECT_EQ(fs::path(m.FlatAt(1.0, "left")->path).filename(), "f1.png");
  EXPECT_EQ(m.FlatAt(0.5, "left"), nullptr);
  // "poses": "multi": every capture its own pose, named after its image.
  io::WriteFileAtomically(
      path, "{" + target +
                R"(, "poses": "multi", "captures": [{"image": "a.png"}, {"image": "b.png"}]})");
  const CaptureManifest multi = LoadManifest(path);
  EXPECT_TRUE(multi.multi_pose);
  EXPECT_EQ(multi.PoseIds().size(), 2u);
  // Without poses: one pose, as before.
  io::WriteFileAtomically(
      path, "{" + target + R"(, "captures": [{"image": "a.png"}, {"image": "b.png"}]})");
  const CaptureManifest single = LoadManifest(path);
  EXPECT_FALSE(single.multi_pose);
  EXPECT_EQ(single.PoseIds(), (std::vector<std::string>{""}));
  // Contradictions are refused, naming the field.
  auto error = [&](const std::string& text) {
    io::WriteFileAtomically(path, text);
    return ErrorOf([&] { LoadManifest(path); });
  };
  EXPECT_THAT(
      error("{" + target + R"(, "captures": [{"image": "a.png", "pose": 1}, {"image": "b.png"}]})"),
      HasSubstr("some captures have a \"pose\" and some do not"));
  EXPECT_THAT(
      error("{" + target + R"(, "poses": "multi", "captures": [{"image": "a.png", "pose": 1}]})"),
      HasSubstr("\"poses\": \"multi\" gives every capture a pose of its own"));
  EXPECT_THAT(error("{" + target + R"(, "captures": [{"image": "a.png", "pose": [1]}]})"),
              HasSubstr("captures[0].pose must be"));
  EXPECT_THAT(error("{" + target + R"(, "poses": "many", "captures": [{"image": "a.png"}]})"),
              HasSubstr("'poses' must be"));
}

// A rig: each capture names its camera; its moments are the pose ids, or with "poses": "multi"
// the images' names without folder and extension; a flat serves the camera it names.
TEST(CaptureManifest, ARigsCapturesNameTheirCamerasAndShareMoments) {
  const fs::path dir = fs::path(::testing::TempDir()) / "manifest_rig_test";
  fs::create_directories(dir);
  const std::string path = (dir / "m.json").string();
  const std::string target =
      R"("target": {"rows": 2, "cols": 2, "tag_size": 0.1, "tag_spacing": 0.3})";
  io::WriteFileAtomically(path, "{" + target + R"(, "poses": "multi", "captures": [
      {"image": "cam0/0001.png", "camera": "cam0"}, {"image": "cam1/0001.png", "camera": "cam1"},
      {"image": "cam0/0002.png", "camera": "cam0"}],
    "flats": [{"image": "f0.png", "level": 1, "camera": "cam0"}]})");
  const CaptureManifest m = LoadManifest(path);
  EXPECT_TRUE(m.multi_pose);
  EXPECT_EQ(m.PoseIds(), (std::vector<std::string>{"0001", "0002"}));
  EXPECT_EQ(m.captures[1].camera, "cam1");
  ASSERT_NE(m.FlatAt(1.0, "0001", "cam0"), nullptr);
  EXPECT_EQ(m.FlatAt(1.0, "0001", "cam1"), nullptr);  // cam0's flat is not cam1's
  auto error = [&](const std::string& captures) {
    io::WriteFileAtomically(path, "{" + target + ", " + captures + "}");
    return ErrorOf([&] { LoadManifest(path); });
  };
  EXPECT_THAT(error(R"("poses": "multi", "captures": [{"image": "a.png", "camera": "cam0"},
                                                   {"image": "b.png"}])"),
              HasSubstr("some captures have a \"camera\" and some do not"));
  EXPECT_THAT(error(R"("captures": [{"image": "a.png", "camera": "cam0"}])"),
              HasSubstr("a rig's captures need their moments"));
  EXPECT_THAT(error(R"("captures": [{"image": "a.png", "camera": "", "pose": 1}])"),
              HasSubstr("captures[0].camera must be a non-empty string"));
  EXPECT_THAT(error(R"("poses": "multi", "captures": [{"image": "x/1.png", "camera": "c"},
                                                   {"image": "y/1.png", "camera": "c"}])"),
              HasSubstr("camera c has two captures of moment '1'"));
}

}  // namespace
}  // namespace orthocal::detect
