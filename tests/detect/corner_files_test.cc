#include "orthocal/detect/corner_files.h"

#include <filesystem>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "orthocal/io/atomic_file.h"
#include "test_support.h"

namespace orthocal::detect {
namespace {

namespace fs = std::filesystem;
using ::orthocal::testing::ErrorOf;
using ::testing::HasSubstr;

class CornerFiles : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::path(::testing::TempDir()) / "corner_files_test";
    fs::create_directories(dir_);
  }
  std::string Write(const std::string& name, const std::string& text) {
    const std::string path = (dir_ / name).string();
    io::WriteFileAtomically(path, text);
    return path;
  }
  CornerFileOptions Size(int w, int h) {
    CornerFileOptions o;
    o.width = w, o.height = h;
    return o;
  }
  fs::path dir_;
};

TEST_F(CornerFiles, ACsvWithoutIdsGivesEachBoardPointAnIdOfItsOwn) {
  const std::string path = Write("c.csv",
                                 "image,board_x,board_y,board_z,pixel_x,pixel_y\n"
                                 "a.png,0,0,0,10.5,20.25\n"
                                 "a.png,0.02,0,0,30.5,20.5\n"
                                 "b.png,0.02,0,0,31.5,21.5\n"
                                 "b.png,0,0.02,0,11.5,41.5\n");
  EXPECT_EQ(CornerFileKindOf(path), CornerFileKind::kCornersCsv);
  const ManifestDetection d = LoadCornerFile(path, Size(640, 480));
  ASSERT_EQ(d.captures.size(), 2u);
  EXPECT_TRUE(d.multi_pose);  // one image, one pose
  EXPECT_EQ(d.captures[0].pose, "a.png");
  EXPECT_EQ(d.captures[0].width, 640);
  EXPECT_EQ(d.captures[0].level, 1.0);
  ASSERT_EQ(d.captures[0].detection.corners.size(), 2u);
  EXPECT_EQ(d.captures[0].detection.corners[0].pixel_x, 10.5);
  EXPECT_EQ(d.captures[0].detection.corners[0].pixel_y, 20.25);
  // The same board point has the same id in both images, a different point another.
  const int a_second = d.captures[0].detection.corners[1].tag_id,
            b_first = d.captures[1].detection.corners[0].tag_id;
  EXPECT_EQ(a_second, b_first);
  EXPECT_NE(d.captures[1].detection.corners[1].tag_id, b_first);
}

TEST_F(CornerFiles, ACsvWithLevelsAndPosesGroupsCapturesIntoViews) {
  const std::string path =
      Write("levels.csv",
            "image,board_x,board_y,board_z,pixel_x,pixel_y,level,pose,tag_id,corner\n"
            "v0_dim.png,0,0,0,10,20,0.5,v0,3,1\n"
            "v0_bright.png,0,0,0,10,20,1,v0,3,1\n"
            "v1_bright.png,0,0,0,50,60,1,v1,3,1\n");
  const ManifestDetection d = LoadCornerFile(path, Size(100, 100));
  ASSERT_EQ(d.captures.size(), 3u);
  EXPECT_EQ(d.captures[0].pose, "v0");
  EXPECT_EQ(d.captures[1].pose, "v0");
  EXPECT_EQ(d.captures[0].level, 0.5);
  EXPECT_EQ(d.captures[2].detection.corners[0].tag_id, 3);
  EXPECT_EQ(d.captures[2].detection.corners[0].corner, 1);
}

TEST_F(CornerFiles, MrcalsVnlIsReadRowByRowOnTheGivenChessboard) {
  const target::TargetSpec board = target::ParseTargetSpec(
      R"({"type": "chessboard", "cols": 3, "rows": 2, "square": 0.03})", "t");
  // Image a: six corners, the fifth not found; image b: no board.
  const std::string path =
      Write("corners.vnl",
            "# filename x y level\n"
            "a.jpg 1 2 0\na.jpg 3 4 0\na.jpg 5 6 1\na.jpg 7 8 0\na.jpg 9 10 -\na.jpg 11 12 0\n"
            "b.jpg - - -\n");
  EXPECT_EQ(CornerFileKindOf(path), CornerFileKind::kMrcalVnl);
  CornerFileOptions o = Size(320, 240);
  o.target = board;
  const ManifestDetection d = LoadCornerFile(path, o);
  ASSERT_EQ(d.captures.size(), 2u);
  const auto& corners = d.captures[0].detection.corners;
  ASSERT_EQ(corners.size(), 5u);
  // Corner k at (k mod cols, k div cols) · square.
  EXPECT_EQ(corners[3].board_x, 0.0);
  EXPECT_DOUBLE_EQ(corners[3].board_y, 0.03);
  EXPECT_EQ(corners[3].pixel_x, 7.0);
  EXPECT_EQ(corners[4].tag_id, 5);  // the missing fifth is skipped, not shifted
  EXPECT_DOUBLE_EQ(corners[4].board_x, 0.06);
  EXPECT_TRUE(d.captures[1].detection.corners.empty());
  // Without the chessboard, or with the wrong one, it says so.
  EXPECT_THAT(ErrorOf([&] { LoadCornerFile(path, Size(320, 240)); }),
              HasSubstr("give the chessboard"));
  o.target = target::ParseTargetSpec(
      R"({"type": "chessboard", "cols": 2, "rows": 2, "square": 0.03})", "t");
  EXPECT_THAT(ErrorOf([&] { LoadCornerFile(path, o); }), HasSubstr("check --target"));
}

TEST_F(CornerFiles, OrthocalsOwnDetectionsReadBackAsTheyWereWritten) {
  ManifestDetection d;
  d.manifest = "m.json";
  d.target = target::ParseTargetSpec(
      R"({"rows": 2, "cols": 2, "tag_size": 0.1, "tag_spacing": 0.3})", "t");
  d.multi_pose = true;
  for (int v = 0; v < 2; ++v) {
    CaptureDetection c;
    c.image = "view" + std::to_string(v) + ".png";
    c.pose = std::to_string(v);
    c.level = 0.75;
    c.width = 64, c.height = 48;
    DetectedCorner k;
    k.tag_id = 2, k.corner = 3, k.board_x = 0.13, k.board_y = 0.01, k.pixel_x = 12.125 + v,
    k.pixel_y = 7.0625;
    k.refined = true;
    c.detection.corners.push_back(k);
    d.captures.push_back(c);
  }
  const std::string path = Write("detections.json", ToJson(d));
  ASSERT_EQ(CornerFileKindOf(path), CornerFileKind::kDetectionsJson);
  const ManifestDetection back = LoadCornerFile(path);
  ASSERT_EQ(back.captures.size(), 2u);
  EXPECT_TRUE(back.multi_pose);
  EXPECT_EQ(back.captures[1].pose, "1");
  EXPECT_EQ(back.captures[1].level, 0.75);
  EXPECT_EQ(back.captures[1].width, 64);
  ASSERT_EQ(back.captures[1].detection.corners.size(), 1u);
  const DetectedCorner& k = back.captures[1].detection.corners[0];
  EXPECT_EQ(k.tag_id, 2);
  EXPECT_EQ(k.corner, 3);
  EXPECT_EQ(k.pixel_x, 13.125);
  EXPECT_EQ(k.board_x, 0.13);
  EXPECT_EQ(back.target.rows, 2);
}

TEST_F(CornerFiles, BadFilesAreRefusedNamingTheProblem) {
  const std::string missing =
      Write("m.csv", "image,board_x,board_y,pixel_x,pixel_y\na.png,0,0,1,2\n");
  EXPECT_THAT(ErrorOf([&] { LoadCornerFile(missing, Size(10, 10)); }),
              HasSubstr("the column 'board_z' is missing"));
  const std::string nan =
      Write("n.csv", "image,board_x,board_y,board_z,pixel_x,pixel_y\na.png,0,0,0,nan,2\n");
  EXPECT_THAT(ErrorOf([&] { LoadCornerFile(nan, Size(10, 10)); }), HasSubstr("n.csv:2"));
  const std::string two = Write("t.csv",
                                "image,board_x,board_y,board_z,pixel_x,pixel_y,level\na.png,0,0,0,"
                                "1,2,1\na.png,1,0,0,1,2,0.5\n");
  EXPECT_THAT(ErrorOf([&] { LoadCornerFile(two, Size(10, 10)); }),
              HasSubstr("different levels or poses"));
  const std::string ok =
      Write("ok.csv", "image,board_x,board_y,board_z,pixel_x,pixel_y\na.png,0,0,0,1,2\n");
  EXPECT_THAT(ErrorOf([&] { LoadCornerFile(ok); }), HasSubstr("--image-size"));
  const std::string json = Write("d.json", R"({"format": "orthocal-detections", "images": []})");
  EXPECT_THAT(ErrorOf([&] { LoadCornerFile(json); }), HasSubstr("'target' is missing"));
  EXPECT_THAT(ErrorOf([&] { LoadCornerFile(Write("x.txt", "hello")); }),
              HasSubstr("not a corner file"));
}

// Issue 28: a `camera` column was ignored and a rig's two cameras merged into one view per image,
// every corner twice. Until rigs are calibrated, both are refused, and so is any column the
// reader does not know.
TEST_F(CornerFiles, UnknownColumnsAndACornerGivenTwiceInAViewAreRefused) {
  const std::string header = "image,board_x,board_y,board_z,pixel_x,pixel_y";
  const std::string typo = Write("typo.csv", header + ",levl\na.png,0,0,0,1,2,1\n");
  EXPECT_THAT(ErrorOf([&] { LoadCornerFile(typo, Size(10, 10)); }),
              HasSubstr("typo.csv: unknown column 'levl' (did you mean 'level'?)"));
  // The same corner twice in one image: by its ids, and by its board point where there are none.
  const std::string twice = Write("twice.csv", header + ",tag_id,corner\n" +
                                                   "a.png,0,0,0,1,2,3,1\n"
                                                   "b.png,0,0,0,1,2,3,1\n"
                                                   "a.png,0,0,0,5,2,3,1\n");
  EXPECT_THAT(ErrorOf([&] { LoadCornerFile(twice, Size(10, 10)); }),
              HasSubstr("twice.csv:4: image a.png gives the corner at board (0, 0) a second time"));
  const std::string point = Write("point.csv", header + "\n" +
                                                   "a.png,0,0,0,1,2\n"
                                                   "a.png,1,0,0,3,2\n"
                                                   "a.png,0,0,0,5,2\n");
  EXPECT_THAT(ErrorOf([&] { LoadCornerFile(point, Size(10, 10)); }),
              HasSubstr("point.csv:4: image a.png gives the corner at board (0, 0) a second time"));
  const std::string json = Write("twice.json", R"({"format": "orthocal-detections",
      "target": {"type": "aprilgrid", "rows": 2, "cols": 2, "tag_size": 0.1, "tag_spacing": 0.3},
      "images": [{"image": "a.png", "width": 10, "height": 10, "corners": [
        {"tag_id": 1, "corner": 2, "board_x": 0, "board_y": 0, "pixel_x": 1, "pixel_y": 2},
        {"tag_id": 1, "corner": 2, "board_x": 0, "board_y": 0, "pixel_x": 5, "pixel_y": 2}]}]})");
  EXPECT_THAT(ErrorOf([&] { LoadCornerFile(json); }),
              HasSubstr("twice.json: images[0]: corner 2 of tag 1 is given twice"));
  // Different images may of course see the same corner.
  const std::string fine = Write("fine.csv", header + ",tag_id,corner\n" +
                                                 "a.png,0,0,0,1,2,3,1\n"
                                                 "b.png,0,0,0,1,2,3,1\n");
  EXPECT_EQ(LoadCornerFile(fine, Size(10, 10)).captures.size(), 2u);
}

// A rig's corners in one file: a camera column names each row's camera; one image name of two
// cameras is one moment (the name without folder and extension), and each camera's corners are
// its own view.
TEST_F(CornerFiles, ACameraColumnGivesARigsCamerasTheirMoments) {
  const std::string header = "camera,image,board_x,board_y,board_z,pixel_x,pixel_y,tag_id,corner";
  const std::string rig = Write("rig.csv", header + "\n" +
                                               "cam0,cam0/0001.png,0,0,0,1,2,0,0\n"
                                               "cam1,cam1/0001.png,0,0,0,5,2,0,0\n"
                                               "cam0,cam0/0002.png,0,0,0,1,3,0,0\n");
  const ManifestDetection d = LoadCornerFile(rig, Size(10, 10));
  ASSERT_TRUE(IsRig(d));
  const auto cameras = SplitByCamera(d);
  ASSERT_EQ(cameras.size(), 2u);
  EXPECT_EQ(cameras[0].first, "cam0");
  ASSERT_EQ(cameras[0].second.captures.size(), 2u);
  EXPECT_EQ(cameras[0].second.captures[0].pose, "0001");
  EXPECT_EQ(cameras[1].second.captures[0].pose, "0001");  // the same moment
  EXPECT_TRUE(cameras[0].second.multi_pose);
  EXPECT_FALSE(cameras[1].second.multi_pose);
  // Without the camera column the same rows are one camera's two images.
  const std::string header1 = "image,board_x,board_y,board_z,pixel_x,pixel_y,tag_id,corner";
  EXPECT_FALSE(
      IsRig(LoadCornerFile(Write("one.csv", header1 + "\na.png,0,0,0,1,2,0,0\n"), Size(10, 10))));
  // A row of no camera, and one camera's two images of one moment.
  EXPECT_THAT(ErrorOf([&] {
                LoadCornerFile(Write("hole.csv", header + "\ncam0,a.png,0,0,0,1,2,0,0\n"
                                                          ",a.png,1,0,0,1,2,1,0\n"),
                               Size(10, 10));
              }),
              HasSubstr("hole.csv:3: the camera is empty"));
  EXPECT_THAT(ErrorOf([&] {
                LoadCornerFile(Write("two.csv", header + "\ncam0,a/1.png,0,0,0,1,2,0,0\n"
                                                         "cam0,b/1.png,0,0,0,1,2,0,0\n"),
                               Size(10, 10));
              }),
              HasSubstr("camera cam0 has two images of moment '1'"));
}

}  // namespace
}  // namespace orthocal::detect
