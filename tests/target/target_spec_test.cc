#include "orthocal/target/target_spec.h"

#include <cstdlib>
#include <filesystem>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "orthocal/target/tag_family.h"
#include "test_support.h"

namespace orthocal::target {
namespace {

using ::orthocal::testing::ErrorOf;
using ::testing::HasSubstr;

TEST(TargetSpec, ParsesTheContractJson) {
  const TargetSpec s = ParseTargetSpec(R"({ "type": "aprilgrid", "family": "tag36h11", "rows": 6,
      "cols": 7, "tag_size": 0.088, "tag_spacing": 0.3, "border_bits": 2, "corner_squares": true,
      "first_id": 5, "units": "m" })",
                                       "spec.json");
  EXPECT_EQ(s.rows, 6);
  EXPECT_EQ(s.cols, 7);
  EXPECT_DOUBLE_EQ(s.gap(), 0.0264);
  EXPECT_EQ(s.first_id, 5);
  EXPECT_TRUE(s.corner_squares);
  // Round trip through the writer.
  const TargetSpec again = ParseTargetSpec(ToJson(s), "again");
  EXPECT_EQ(again.cols, 7);
  EXPECT_EQ(again.tag_size, s.tag_size);
}

TEST(TargetSpec, ReadsKalibrYamlInBothSpellings) {
  const TargetSpec a = ParseTargetSpec(
      "target_type: 'aprilgrid' # comment\ntagCols: 6\ntagRows: 5\ntagSize: 0.088\ntagSpacing: "
      "0.3\n",
      "april.yaml");
  EXPECT_EQ(a.rows, 5);
  EXPECT_EQ(a.cols, 6);
  EXPECT_EQ(a.border_bits, 2);
  EXPECT_TRUE(a.corner_squares);
  const TargetSpec b = ParseTargetSpec(
      "target_type: \"aprilgrid\"\ntag_rows: 6\ntag_cols: 6\ntag_size: 0.02\ntag_spacing: 0.25\n",
      "b.yaml");
  EXPECT_DOUBLE_EQ(b.tag_spacing, 0.25);
}

TEST(TargetSpec, ReadsRealKalibrFiles) {
  const char* root = std::getenv("ORTHOCAL_REALDATA");
  if (root == nullptr) GTEST_SKIP() << "ORTHOCAL_REALDATA is not set; skipping the real-data check";
  const std::string path = std::string(root) + "/yac/aprilgrid/target.yaml";
  if (!std::filesystem::exists(path)) GTEST_SKIP() << path << " is missing";
  const TargetSpec s = LoadTargetSpec(path);
  EXPECT_EQ(s.rows, 6);
  EXPECT_EQ(s.cols, 6);
  EXPECT_DOUBLE_EQ(s.tag_size, 0.088);
  EXPECT_DOUBLE_EQ(s.tag_spacing, 0.3);
}

TEST(TargetSpec, KnowsEveryFamilyLibapriltagShips) {
  for (const std::string& name : TagFamilyNames()) {
    const TagFamilyInfo f = GetTagFamily(name);
    EXPECT_GT(f.codes, 0) << name;
    const TagCells c = GetTagCells(name, 0, 1);
    EXPECT_EQ(c.border_cells, f.width_at_border) << name;
  }
  EXPECT_EQ(GetTagFamily("tag36h11").codes, 587);
  EXPECT_TRUE(GetTagFamily("tag36h11").classic());
  EXPECT_FALSE(GetTagFamily("tagStandard41h12").classic());
  // The 2-bit variant has one more black cell on every side, and the same data.
  const TagCells one = GetTagCells("tag36h11", 3, 1), two = GetTagCells("tag36h11", 3, 2);
  ASSERT_EQ(two.cells, one.cells + 2);
  for (int r = 0; r < one.cells; ++r) {
    for (int c = 0; c < one.cells; ++c) EXPECT_EQ(one.at(r, c), two.at(r + 1, c + 1));
  }
  for (int k = 0; k < two.cells; ++k) {
    EXPECT_EQ(two.at(0, k), 1);
    EXPECT_EQ(two.at(k, 0), 1);
    EXPECT_EQ(two.at(1, k), 1);  // the family's own border ring, now the inner one
  }
}

TEST(TargetSpec, RejectionsNameTheField) {
  // A valid spec with `fields` (", \"key\": value, ...") replacing or adding fields.
  auto spec = [](const std::string& fields) {
    nlohmann::json j = {{"rows", 6}, {"cols", 6}, {"tag_size", 0.088}, {"tag_spacing", 0.3}};
    const nlohmann::json more = nlohmann::json::parse("{" + fields.substr(1) + "}");
    for (const auto& [key, value] : more.items()) j[key] = value;
    return ErrorOf([&] { ParseTargetSpec(j.dump(), "t.json"); });
  };
  EXPECT_THAT(spec(", \"family\": \"tag99h1\""),
              HasSubstr("t.json: family: unknown tag family 'tag99h1'"));
  EXPECT_THAT(spec(", \"family\": \"tag99h1\""), HasSubstr("tag36h11"));
  EXPECT_THAT(ErrorOf([] {
                ParseTargetSpec(R"({"rows": 6, "cols": 6, "tag_size": 0.088, "tag_spacing": 0})",
                                "t.json");
              }),
              HasSubstr("tag_spacing must be > 0"));
  EXPECT_THAT(ErrorOf([] {
                ParseTargetSpec(R"({"rows": 6, "cols": 6, "tag_size": -1, "tag_spacing": 0.3})",
                                "t.json");
              }),
              HasSubstr("tag_size must be a positive length"));
  EXPECT_THAT(spec(", \"first_id\": 580"), HasSubstr("ids 580..615 go beyond tag36h11's 587 tags"));
  EXPECT_THAT(spec(", \"family\": \"tag16h5\""), HasSubstr("go beyond tag16h5's 30 tags"));
  EXPECT_THAT(spec(", \"border_bits\": 3"),
              HasSubstr("border_bits must be 1 (AprilRobotics) or 2 (Kalibr)"));
  EXPECT_THAT(spec(", \"family\": \"tagStandard41h12\", \"border_bits\": 2"),
              HasSubstr("border_bits 2 needs a classic family"));
  EXPECT_THAT(
      spec(", \"family\": \"tagStandard41h12\", \"border_bits\": 1, \"corner_squares\": true"),
      HasSubstr("corner_squares need a classic family"));
  EXPECT_THAT(spec(", \"colour\": \"red\""), HasSubstr("unknown field 'colour'"));
  EXPECT_THAT(spec(", \"units\": \"furlong\""), HasSubstr("units 'furlong' unknown"));
  EXPECT_THAT(spec(", \"rows\": 0"),
              HasSubstr("t.json.rows is 0; it must be an integer from 1 to 500"));
  EXPECT_THAT(spec(", \"type\": \"checkerboard\""),
              HasSubstr("type 'checkerboard' is not supported"));
  EXPECT_THAT(
      ErrorOf([] { ParseTargetSpec(R"({"rows": 6, "cols": 6, "tag_size": 0.088})", "t.json"); }),
      HasSubstr("missing 'tag_spacing'"));
  EXPECT_THAT(ErrorOf([] { ParseTargetSpec("{\"rows\": 6,", "t.json"); }),
              HasSubstr("not valid JSON"));
  EXPECT_THAT(ErrorOf([] { ParseTargetSpec("target_type: 'checkerboard'\n", "k.yaml"); }),
              HasSubstr("target_type 'checkerboard' is not supported"));
  EXPECT_THAT(ErrorOf([] {
                ParseTargetSpec("target_type: 'aprilgrid'\ntagRows: 6\ntagCols: six\n", "k.yaml");
              }),
              HasSubstr("'tagCols' must be a finite decimal number, got 'six'"));
  EXPECT_THAT(ErrorOf([] { ParseTargetSpec("hello", "x.txt"); }),
              HasSubstr("neither a JSON target spec"));
}

}  // namespace
}  // namespace orthocal::target

namespace orthocal::target {
namespace {

TEST(TargetSpec, ReadsAChessboardAndWritesItBack) {
  const TargetSpec s = ParseTargetSpec(
      R"({"type": "chessboard", "cols": 9, "rows": 6, "square": 0.025, "units": "m"})", "cb.json");
  EXPECT_TRUE(s.is_chessboard());
  EXPECT_EQ(s.cols, 9);
  EXPECT_EQ(s.rows, 6);
  EXPECT_DOUBLE_EQ(s.square, 0.025);
  EXPECT_EQ(s.detector, "orthocal");
  const TargetSpec again = ParseTargetSpec(ToJson(s), "again");
  EXPECT_TRUE(again.is_chessboard());
  EXPECT_DOUBLE_EQ(again.square, 0.025);
}

TEST(TargetSpec, RejectsBadChessboards) {
  EXPECT_THAT(orthocal::testing::ErrorOf([] {
                ParseTargetSpec(R"({"type": "chessboard", "cols": 9, "rows": 6})", "cb.json");
              }),
              ::testing::HasSubstr("square"));
  EXPECT_THAT(orthocal::testing::ErrorOf([] {
                ParseTargetSpec(R"({"type": "chessboard", "cols": 1, "rows": 6, "square": 1})",
                                "cb.json");
              }),
              ::testing::HasSubstr("cols is 1; it must be an integer from 2 to 500"));
  EXPECT_THAT(orthocal::testing::ErrorOf([] {
                ParseTargetSpec(
                    R"({"type": "chessboard", "cols": 9, "rows": 6, "square": 1, "detector": "x"})",
                    "cb.json");
              }),
              ::testing::HasSubstr("classic"));
  EXPECT_THAT(orthocal::testing::ErrorOf([] {
                ParseTargetSpec(
                    R"({"type": "chessboard", "cols": 9, "rows": 6, "square": 1, "tag_size": 2})",
                    "cb.json");
              }),
              ::testing::HasSubstr("unknown field 'tag_size'"));
}

}  // namespace
}  // namespace orthocal::target
