#include "orthocal/detect/manifest_detection.h"

#include <cmath>
#include <map>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "orthocal/core/lattice.h"
#include "orthocal/io/atomic_file.h"
#include "orthocal/plane/lattice_assembly.h"

namespace orthocal::detect {
namespace {

const std::string kDemo = std::string(ORTHOCAL_SOURCE_DIR) + "/testdata/demo";

TEST(ManifestDetection, DemoSetGivesACompleteLatticeWithTrueIntensities) {
  const ManifestDetection d = DetectManifest(LoadManifest(kDemo + "/manifest.json"));
  ASSERT_EQ(d.captures.size(), 6u);
  for (const CaptureDetection& c : d.captures) {
    EXPECT_EQ(c.detection.tags_detected, 36) << c.image;
    EXPECT_TRUE(c.missing_tags.empty());
    EXPECT_EQ(c.intensity_source, "flat");
  }
  // Intensities from the flats against the truth's expected DN. Per pixel the noise is
  // √(1.5² + (DN − 6)/4), about 6 DN at 150 DN; the mean of the middle 80 % of the 15 × 15
  // window has about σ/13 ≈ 0.5 DN (a 5 × 5 median had 1.25·σ/5 ≈ 1.6 DN).
  const auto truth = nlohmann::json::parse(io::ReadFile(kDemo + "/truth.json"));
  std::map<std::tuple<int, int, double>, double> expected;
  for (const auto& p : truth["points"]) {
    expected[{p["tag_id"].get<int>(), p["corner"].get<int>(), p["level"].get<double>()}] =
        p["intensity"].get<double>();
  }
  double sum2 = 0, sum = 0;
  int n = 0;
  for (const CaptureDetection& c : d.captures) {
    for (const DetectedCorner& k : c.detection.corners) {
      if (!k.intensity) continue;
      const double e = *k.intensity - expected.at({k.tag_id, k.corner, c.level});
      sum2 += e * e;
      sum += e;
      ++n;
    }
  }
  EXPECT_GT(n, 800);
  EXPECT_LT(std::sqrt(sum2 / n), 0.8);
  EXPECT_LT(std::abs(sum / n), 0.15);  // no bias: a trimmed mean of a symmetric noise
  // The lattice: 36 tags × 4 corners × 6 captures, complete, two cycles per level.
  const plane::LatticeObservations lattice = plane::AssembleLattice(d, true);
  EXPECT_EQ(lattice.x.rows() + lattice.dropped_without_intensity, 864);
  const plane::LatticeObservations geometry = plane::AssembleLattice(d, false);
  EXPECT_EQ(geometry.x.rows(), 864);
  EXPECT_TRUE(geometry.complete);
  EXPECT_EQ(AnalyzeLattice(geometry.x).cycles, 2);
  ASSERT_EQ(geometry.levels.size(), 3u);
  EXPECT_EQ(geometry.levels[0].captures, 2);
  // The contract JSON.
  const auto j = nlohmann::json::parse(ToJson(d));
  ASSERT_EQ(j["images"].size(), 6u);
  const auto& image = j["images"][0];
  for (const char* key : {"image", "level", "tags_detected", "tags_rejected", "corners"}) {
    EXPECT_TRUE(image.contains(key)) << key;
  }
  for (const char* key :
       {"tag_id", "corner", "board_x", "board_y", "pixel_x", "pixel_y", "intensity"}) {
    EXPECT_TRUE(image["corners"][0].contains(key)) << key;
  }
}

TEST(ManifestDetection, WithoutFlatsTheWhiteGapsAreSampled) {
  const std::string dir = ::testing::TempDir() + "/noflats";
  io::WriteFileAtomically(
      dir + "/m.json",
      R"({"target": )" + target::ToJson(LoadManifest(kDemo + "/manifest.json").target) +
          R"(, "captures": [{"image": ")" + kDemo + R"(/captures/level_1_1.png"}]})");
  const ManifestDetection d = DetectManifest(LoadManifest(dir + "/m.json"));
  ASSERT_EQ(d.captures.size(), 1u);
  EXPECT_EQ(d.captures[0].intensity_source, "white_gaps");
  EXPECT_GT(d.captures[0].white_samples.size(), 150u);  // 180 gap points on a 6 x 6 grid
  EXPECT_EQ(d.captures[0].level, 1.0);
  for (const DetectedCorner& k : d.captures[0].detection.corners)
    EXPECT_FALSE(k.intensity.has_value());
}

}  // namespace
}  // namespace orthocal::detect
