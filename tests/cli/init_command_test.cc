// orthocal init as a user runs it: the demo's folder rebuilds the demo's manifest; JPEGs with EXIF
// exposures get their levels from exposure time × ISO; poses by detection, pattern and multi.
#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <set>
#include <string>
#include <tuple>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "cli/cli_runner.h"
#include "orthocal/detect/capture_manifest.h"
#include "orthocal/io/exif.h"

namespace {

namespace fs = std::filesystem;
using ::orthocal::testing::RunOrthocal;
using ::testing::HasSubstr;

fs::path Scratch(const std::string& name) {
  const fs::path d =
      fs::path(::testing::TempDir()) / ("init_cli_" + std::to_string(getpid())) / name;
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

const std::string kDemo = std::string(ORTHOCAL_SOURCE_DIR) + "/testdata/demo";

// The demo's inline target as a file of its own.
std::string TargetFile(const fs::path& dir) {
  const std::string text = orthocal::testing::ReadWholeFile(kDemo + "/manifest.json");
  const size_t begin = text.find('{', text.find("\"target\""));
  const size_t end = text.find('}', begin) + 1;
  const fs::path t = dir / "target.json";
  std::ofstream(t) << text.substr(begin, end - begin);
  return t.string();
}

using Image = std::tuple<std::string, double, std::string>;  // canonical path, level, pose
std::set<Image> Images(const std::vector<orthocal::detect::ManifestImage>& images) {
  std::set<Image> out;
  for (const auto& m : images) out.insert({fs::weakly_canonical(m.path).string(), m.level, m.pose});
  return out;
}

TEST(InitCommand, TheDemosFolderRebuildsTheDemosManifest) {
  const fs::path dir = Scratch("demo");
  const std::string manifest = (dir / "manifest.json").string();
  const auto r = RunOrthocal("init " + kDemo + " -t " + TargetFile(dir) + " -o " + manifest);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("levels: from the file names"));
  EXPECT_THAT(r.out, HasSubstr("1 pose(s)"));
  EXPECT_THAT(r.out, HasSubstr("captures: 6 at level(s) 0.25 x2, 0.5 x2, 1 x2"));
  EXPECT_THAT(r.out, HasSubstr("dark frames: 1"));
  const orthocal::detect::CaptureManifest got = orthocal::detect::LoadManifest(manifest);
  const orthocal::detect::CaptureManifest want =
      orthocal::detect::LoadManifest(kDemo + "/manifest.json");
  EXPECT_EQ(Images(got.captures), Images(want.captures));
  EXPECT_EQ(Images(got.flats), Images(want.flats));
  EXPECT_EQ(got.multi_pose, want.multi_pose);
  EXPECT_EQ(got.target.rows, want.target.rows);
  EXPECT_EQ(got.target.tag_size, want.target.tag_size);
  // And it calibrates.
  EXPECT_EQ(RunOrthocal("calibrate " + manifest + " -o " + (dir / "calib.json").string()).exit_code,
            0);
}

// A JPEG with an APP1 EXIF block holding ExposureTime (RATIONAL) and ISO (SHORT) in its Exif IFD,
// written byte by byte here in either byte order.
std::string ExifJpeg(const cv::Mat& image, unsigned num, unsigned den, unsigned iso,
                     bool big_endian) {
  std::string t;
  auto u16 = [&](unsigned v) {
    if (big_endian)
      t += {static_cast<char>(v >> 8), static_cast<char>(v & 0xff)};
    else
      t += {static_cast<char>(v & 0xff), static_cast<char>(v >> 8)};
  };
  auto u32 = [&](unsigned v) {
    for (int i = 0; i < 4; ++i)
      t += static_cast<char>((v >> (8 * (big_endian ? 3 - i : i))) & 0xff);
  };
  t += big_endian ? std::string("MM\0*", 4) : std::string("II*\0", 4);
  u32(8);                                // IFD0 at 8
  u16(1);                                // one entry: the Exif IFD pointer
  u16(0x8769), u16(4), u32(1), u32(26);  // Exif IFD at 8 + 2 + 12 + 4 = 26
  u32(0);                                // no IFD1
  u16(2);                                // Exif IFD: two entries
  u16(0x829A), u16(5), u32(1), u32(56);  // ExposureTime at 26 + 2 + 24 + 4 = 56
  u16(0x8827), u16(3), u32(1), u16(iso), u16(0);
  u32(0);
  u32(num), u32(den);
  std::vector<uchar> jpeg;
  cv::imencode(".jpg", image, jpeg);
  const std::string body(jpeg.begin() + 2, jpeg.end());
  const std::string app1 = std::string("Exif\0\0", 6) + t;
  const size_t length = app1.size() + 2;
  return std::string("\xff\xd8\xff\xe1", 4) + static_cast<char>(length >> 8) +
         static_cast<char>(length & 0xff) + app1 + body;
}

TEST(InitCommand, LevelsComeFromTheExifExposureTimesIso) {
  const fs::path dir = Scratch("exif");
  const cv::Mat demo = cv::imread(kDemo + "/captures/level_1_1.png", cv::IMREAD_GRAYSCALE);
  ASSERT_FALSE(demo.empty());
  // 1/100 s at ISO 200, 1/50 s at 200, 1/25 s at 400: exposures 2, 4, 16 (× 1/1000): levels 1/8,
  // 1/4, 1.
  struct Shot {
    const char* name;
    unsigned num, den, iso;
    bool big;
    double level;
  };
  const std::vector<Shot> shots = {{"IMG_0003.jpg", 1, 25, 400, false, 1.0},
                                   {"IMG_0001.jpg", 1, 100, 200, true, 0.125},
                                   {"IMG_0002.jpg", 10, 500, 200, false, 0.25}};
  for (const Shot& s : shots) {
    std::ofstream(dir / s.name, std::ios::binary) << ExifJpeg(demo, s.num, s.den, s.iso, s.big);
    const orthocal::io::ExifExposure e = orthocal::io::ReadExifExposure((dir / s.name).string());
    ASSERT_TRUE(e.exposure_s && e.iso) << s.name;
    EXPECT_DOUBLE_EQ(*e.exposure_s, static_cast<double>(s.num) / s.den);
    EXPECT_EQ(*e.iso, s.iso);
  }
  const std::string manifest = (dir / "manifest.json").string();
  const auto r = RunOrthocal("init " + dir.string() + " -t " + TargetFile(dir) +
                             " --poses one -o " + manifest);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("levels: EXIF exposure time x ISO"));
  const orthocal::detect::CaptureManifest m = orthocal::detect::LoadManifest(manifest);
  ASSERT_EQ(m.captures.size(), 3u);
  for (const Shot& s : shots) {
    const auto it = std::find_if(m.captures.begin(), m.captures.end(), [&](const auto& c) {
      return fs::path(c.path).filename() == s.name;
    });
    ASSERT_NE(it, m.captures.end()) << s.name;
    EXPECT_DOUBLE_EQ(it->level, s.level) << s.name;
  }
  // A JPEG without EXIF, asked for its EXIF levels, is named.
  cv::imwrite((dir / "IMG_0004.jpg").string(), demo);
  const auto bad = RunOrthocal("init " + dir.string() + " -t " + TargetFile(dir) +
                               " --levels exif -o " + manifest);
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_THAT(bad.err, HasSubstr("IMG_0004.jpg: no EXIF exposure time"));
  // Cut anywhere inside its EXIF segment (2 + 4 + 6 + 64 bytes), a file gives no values, and no
  // crash; a cut after it loses nothing.
  const std::string whole = ExifJpeg(demo, 1, 25, 400, false);
  for (size_t cut = 0; cut < 76; ++cut) {
    const orthocal::io::ExifExposure e = orthocal::io::ParseExifExposure(whole.substr(0, cut));
    EXPECT_FALSE(e.exposure_s || e.iso) << cut;
  }
  EXPECT_TRUE(orthocal::io::ParseExifExposure(whole.substr(0, 76)).exposure_s.has_value());
}

// The same with JPEGs whose EXIF another writer made (PIL, python3-pil): its ExposureTime and
// ISOSpeedRatings in IFD0 as PIL writes them.
TEST(InitCommand, LevelsComeFromExifThatPilWrote) {
  if (std::system("/usr/bin/python3 -c 'import PIL, numpy' > /dev/null 2>&1") != 0) {
    GTEST_SKIP() << "python3-pil is not installed: no second EXIF writer to check against";
  }
  const fs::path dir = Scratch("pil");
  const std::string script = (dir / "write.py").string();
  std::ofstream(script) << R"(import sys
from PIL import Image, TiffImagePlugin
import numpy as np
image = Image.open(sys.argv[1]).convert("L")
for name, num, den, iso in [("a.jpg", 1, 200, 100), ("b.jpg", 1, 100, 100), ("c.jpg", 1, 50, 200)]:
    exif = Image.Exif()
    exif[0x829A] = TiffImagePlugin.IFDRational(num, den)
    exif[0x8827] = iso
    image.save(sys.argv[2] + "/" + name, exif=exif.tobytes())
)";
  ASSERT_EQ(std::system(("/usr/bin/python3 " + script + " " + kDemo + "/captures/level_1_1.png " +
                         dir.string())
                            .c_str()),
            0);
  const orthocal::io::ExifExposure e = orthocal::io::ReadExifExposure((dir / "b.jpg").string());
  ASSERT_TRUE(e.exposure_s && e.iso);
  EXPECT_DOUBLE_EQ(*e.exposure_s, 0.01);
  EXPECT_EQ(*e.iso, 100);
  const std::string manifest = (dir / "manifest.json").string();
  const auto r = RunOrthocal("init " + dir.string() + " -t " + TargetFile(dir) +
                             " --poses one -o " + manifest);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  std::vector<double> levels;
  for (const auto& c : orthocal::detect::LoadManifest(manifest).captures) levels.push_back(c.level);
  EXPECT_EQ(levels,
            (std::vector<double>{0.125, 0.25, 1.0}));  // 1/200 x 100, 1/100 x 100, 1/50 x 200
}

TEST(InitCommand, PosesByDetectionPatternOrOnePerCapture) {
  const fs::path dir = Scratch("poses");
  const cv::Mat demo = cv::imread(kDemo + "/captures/level_1_1.png", cv::IMREAD_GRAYSCALE);
  cv::Mat moved;
  const cv::Mat shift = (cv::Mat_<double>(2, 3) << 1, 0, 12, 0, 1, -7);
  cv::warpAffine(demo, moved, shift, demo.size(), cv::INTER_LINEAR, cv::BORDER_REPLICATE);
  cv::imwrite((dir / "a_view1.png").string(), demo);
  cv::imwrite((dir / "b_view1.png").string(),
              cv::imread(kDemo + "/captures/level_1_2.png", cv::IMREAD_GRAYSCALE));
  cv::imwrite((dir / "c_view2.png").string(), moved);
  const std::string manifest = (dir / "manifest.json").string();
  const std::string target = TargetFile(dir);
  auto poses = [&](const std::string& args) {
    const auto r =
        RunOrthocal("init " + dir.string() + " -t " + target + " " + args + " -o " + manifest);
    EXPECT_EQ(r.exit_code, 0) << r.err;
    std::vector<std::string> ids;
    for (const auto& c : orthocal::detect::LoadManifest(manifest).captures) ids.push_back(c.pose);
    return ids;
  };
  EXPECT_EQ(poses("--poses detect"), (std::vector<std::string>{"0", "0", "1"}));
  EXPECT_EQ(poses("--poses pattern --pose-regex 'view([0-9]+)'"),
            (std::vector<std::string>{"1", "1", "2"}));
  EXPECT_THAT(orthocal::testing::ReadWholeFile(manifest), ::testing::Not(HasSubstr("\"level\"")));
  poses("--poses multi");
  EXPECT_THAT(orthocal::testing::ReadWholeFile(manifest), HasSubstr("\"poses\": \"multi\""));
  // Inputs that name nothing, and a bad mode, get one line and exit code 2.
  const auto none =
      RunOrthocal("init " + (dir / "absent").string() + " -t " + target + " -o " + manifest);
  EXPECT_EQ(none.exit_code, 2);
  EXPECT_THAT(none.err, HasSubstr("no such folder or image"));
  const auto mode =
      RunOrthocal("init " + dir.string() + " -t " + target + " --levels guess -o " + manifest);
  EXPECT_EQ(mode.exit_code, 2);
  EXPECT_THAT(mode.err, HasSubstr("give auto, pattern, exif or one"));
}

}  // namespace
