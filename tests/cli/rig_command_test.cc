// A rig as a user calibrates it: a simulated stereo pair's corners in one corners CSV with a
// `camera` column, `orthocal calibrate` into a rig's calib.json, checked against the simulator's
// extrinsics; its exports read back by their consumers (tests/interop/read_rig_exports.py:
// OpenCV's FileStorage and stereoRectify, PyYAML for Kalibr, mrcal, ROS's parser), whose
// projections into the second camera and whose rectified pair are checked against orthocal's own
// models; and the rig's bad input refused.
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <string>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "cli/cli_runner.h"
#include "orthocal/camera/rig_calibration.h"
#include "orthocal/io/csv.h"
#include "orthocal/model/calibration_file.h"
#include "orthocal/sim/ground_truth.h"
#include "orthocal/sim/simulate.h"
#include "orthocal/target/board_geometry.h"
#include "orthocal/target/target_spec.h"
#include "support/rig_scene.h"
#include "support/truth_detections.h"

namespace {

namespace fs = std::filesystem;
using ::orthocal::testing::ReadWholeFile;
using ::orthocal::testing::RunOrthocal;
using ::testing::HasSubstr;

// One corners CSV for the rig: every camera's corners, named by a camera column; the moment is
// the image's name, which both cameras share.
void WriteRigCsv(
    const std::string& path,
    const std::vector<std::pair<std::string, orthocal::detect::ManifestDetection>>& cams) {
  std::ofstream f(path);
  f.precision(17);
  f << "camera,image,board_x,board_y,board_z,pixel_x,pixel_y,tag_id,corner\n";
  for (const auto& [id, d] : cams) {
    for (const orthocal::detect::CaptureDetection& c : d.captures) {
      for (const orthocal::detect::DetectedCorner& k : c.detection.corners) {
        f << id << ",moment_" << c.pose << "," << k.board_x << "," << k.board_y << "," << k.board_z
          << "," << k.pixel_x << "," << k.pixel_y << "," << k.tag_id << "," << k.corner << "\n";
      }
    }
  }
}

class RigCommand : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new fs::path(fs::path(::testing::TempDir()) / ("rig_cli_" + std::to_string(getpid())));
    fs::remove_all(*dir_);
    fs::create_directories(*dir_);
    const orthocal::sim::Scene first = orthocal::RigReference(30, 11);
    const orthocal::sim::Scene second = orthocal::RigSecond(first, orthocal::RigTruth());
    WriteRigCsv(At("rig.csv"), {{"left", orthocal::TruthDetections(first, 0.05, 7)},
                                {"right", orthocal::TruthDetections(second, 0.05, 8)}});
    run_ = new orthocal::testing::RunResult(
        RunOrthocal("calibrate " + At("rig.csv") + " --image-size 752x480 -o " + At("rig.json") +
                    " --report " + At("report")));
  }
  static void TearDownTestSuite() {
    if (!std::getenv("KEEP")) fs::remove_all(*dir_);
    delete dir_;
    delete run_;
  }
  static std::string At(const std::string& name) { return (*dir_ / name).string(); }
  static fs::path* dir_;
  static orthocal::testing::RunResult* run_;
};
fs::path* RigCommand::dir_ = nullptr;
orthocal::testing::RunResult* RigCommand::run_ = nullptr;

TEST_F(RigCommand, CalibratesAStereoPairFromOneCornersFileWithACameraColumn) {
  ASSERT_EQ(run_->exit_code, 0) << run_->err;
  EXPECT_THAT(run_->out, HasSubstr("a rig of 2 cameras (left the reference), 30 moments"));
  EXPECT_THAT(run_->out, HasSubstr("right from left: baseline"));
  EXPECT_THAT(run_->out, HasSubstr("wrote " + At("rig.json")));
  const orthocal::model::RigModel rig = orthocal::model::LoadRigCalibration(At("rig.json"));
  ASSERT_EQ(rig.cameras.size(), 2u);
  const orthocal::model::ViewPose truth = orthocal::RigTruth();
  const orthocal::model::ViewPose& got = rig.cameras[1].camera_from_reference;
  const double deg = orthocal::camera::RotationDifferenceDeg(got, truth);
  const double mm = 1000 * (got.translation - truth.translation).norm();
  std::printf("right from left: %.4f deg, %.4f mm from the truth (0.05 px noise)\n", deg, mm);
  EXPECT_LT(deg, 0.05);
  EXPECT_LT(mm, 0.1);
  // Each camera's model in the file is a camera calibration of its own, with its views at the
  // rig's poses.
  for (const orthocal::model::RigModel::Camera& c : rig.cameras) {
    EXPECT_EQ(c.model.views.size(), 30u) << c.id;
    EXPECT_NEAR(c.model.summary.rms, c.rms, 1e-6 + 1e-4 * c.rms) << c.id;
  }
  // The rectified pair's check on the rig's own corners: their noise, and no offset.
  const size_t at = run_->out.find("px RMS apart in rows");
  ASSERT_NE(at, std::string::npos) << run_->out;
  const double rows_rms = std::stod(run_->out.substr(run_->out.rfind(" lie ", at) + 5));
  EXPECT_LT(rows_rms, 0.1);  // 0.05 px a coordinate in each camera
  // The report: the rig's page, each camera's beside it, every image it shows there.
  const std::string index = ReadWholeFile(At("report/index.html"));
  EXPECT_THAT(index, HasSubstr("<h2>Extrinsics</h2>"));
  EXPECT_THAT(index, HasSubstr("The rectified pair"));
  for (const std::string cam : {"left", "right"}) {
    EXPECT_TRUE(fs::exists(At("report/" + cam + "/index.html"))) << cam;
    EXPECT_TRUE(fs::exists(At("report/" + cam + "/coverage.png"))) << cam;
    EXPECT_THAT(index, HasSubstr("src=\"" + cam + "/coverage.png\""));
  }
  // One camera of it, for the commands that take one camera.
  const auto one = RunOrthocal("export " + At("rig.json") + " --camera right --format opencv -o " +
                               At("right.yml"));
  EXPECT_EQ(one.exit_code, 0) << one.err;
}

// The points where both cameras see: a grid of the left camera's covered pixels, 1.3 m out along
// their rays, kept where the right camera's model covers their pixel.
struct SharedPoints {
  std::vector<Eigen::Vector3d> points;
  std::vector<Eigen::Vector2d> left, right;
};
SharedPoints Shared(const orthocal::model::RigModel& rig) {
  const orthocal::model::CameraModel& a = rig.cameras[0].model;
  const orthocal::model::CameraModel& b = rig.cameras[1].model;
  const orthocal::model::ViewPose& e = rig.cameras[1].camera_from_reference;
  SharedPoints s;
  for (int y = 4; y < a.height; y += 12) {
    for (int x = 4; x < a.width; x += 12) {
      const Eigen::Vector2d px(x, y);
      if (!a.Covered(px)) continue;
      const auto ray = a.Unproject(px, a.DefaultLevel());
      if (!ray || ray->z() <= 0.3) continue;
      const Eigen::Vector3d p = *ray * (1.3 / ray->z());
      const auto q = b.Project(e.Apply(p), b.DefaultLevel());
      if (!q || !b.Covered(*q)) continue;
      s.points.push_back(p);
      s.left.push_back(px);
      s.right.push_back(*q);
    }
  }
  return s;
}

std::vector<std::vector<double>> ReadRows(const std::string& path) {
  const orthocal::io::TextTable t = orthocal::io::ReadTextTable(path, ',');
  std::vector<std::vector<double>> rows;
  for (size_t r = 0; r < t.rows.size(); ++r) {
    std::vector<double> row;
    for (size_t c = 0; c < t.header.size(); ++c) row.push_back(std::stod(t.rows[r][c]));
    rows.push_back(row);
  }
  return rows;
}

TEST_F(RigCommand, ExportsAreReadBackByTheirConsumersAndAgreeWithOrthocal) {
  ASSERT_EQ(run_->exit_code, 0) << run_->err;
  for (const std::string& a :
       {"--format opencv -o " + At("stereo.yml"), "--format kalibr -o " + At("camchain.yaml"),
        "--format mrcal -o " + At("mrcal"), "--format ros -o " + At("ros")}) {
    const auto r = RunOrthocal("export " + At("rig.json") + " " + a);
    ASSERT_EQ(r.exit_code, 0) << a << ": " << r.err;
  }
  if (std::system("/usr/bin/python3 -c 'import cv2, yaml, numpy' > /dev/null 2>&1") != 0) {
    GTEST_SKIP() << "python3-opencv, python3-yaml or python3-numpy is not installed: the rig's "
                    "exports were written but not read back by their consumers";
  }
  const orthocal::model::RigModel rig = orthocal::model::LoadRigCalibration(At("rig.json"));
  const SharedPoints s = Shared(rig);
  ASSERT_GT(s.points.size(), 300u);
  {
    std::ofstream p(At("points.csv")), x(At("pixels.csv"));
    p.precision(17);
    x.precision(17);
    p << "x,y,z\n";
    x << "x0,y0,x1,y1\n";
    for (size_t i = 0; i < s.points.size(); ++i) {
      p << s.points[i].x() << "," << s.points[i].y() << "," << s.points[i].z() << "\n";
      x << s.left[i].x() << "," << s.left[i].y() << "," << s.right[i].x() << "," << s.right[i].y()
        << "\n";
    }
  }
  ASSERT_EQ(std::system(("/usr/bin/python3 " + std::string(ORTHOCAL_SOURCE_DIR) +
                         "/tests/interop/read_rig_exports.py " + dir_->string() + " > " +
                         At("read.out") + " 2>&1")
                            .c_str()),
            0)
      << ReadWholeFile(At("read.out"));
  const std::string said = ReadWholeFile(At("read.out"));
  EXPECT_THAT(said, HasSubstr("stereoRectify on stereo.yml's K, D, R, T reproduces its R1, R2, "
                              "P1, P2, Q"));
  // The second camera's pixel of a point of the first camera's frame, through each export's own
  // extrinsics and intrinsics, where orthocal's rig puts it.
  const bool have_mrcal = said.find("mrcal read both") != std::string::npos;
  for (const std::string name : {"stereo.yml", "camchain.yaml", "mrcal"}) {
    if (name == "mrcal" && !have_mrcal) {
      std::printf("python3-mrcal is not installed: the .cameramodel files were not read back\n");
      continue;
    }
    const auto rows = ReadRows(At(name + ".right.csv"));
    ASSERT_EQ(rows.size(), s.points.size()) << name;
    double sum = 0;
    for (size_t i = 0; i < rows.size(); ++i)
      sum += (Eigen::Vector2d(rows[i][0], rows[i][1]) - s.right[i]).squaredNorm();
    const double rms = std::sqrt(sum / rows.size());
    std::printf(
        "%-14s the second camera's pixels through its extrinsics: %.4f px RMS from orthocal\n",
        name.c_str(), rms);
    EXPECT_LT(rms, 0.05) << name;
  }
  // The rectified pair (OpenCV's yml and ROS's camera_info): one point's rectified pixels in the
  // two cameras lie on one row.
  for (const std::string name : {"stereo.yml", "ros"}) {
    const auto rows = ReadRows(At(name + ".rect.csv"));
    ASSERT_EQ(rows.size(), s.points.size()) << name;
    double sum = 0;
    for (const auto& r : rows) sum += (r[1] - r[3]) * (r[1] - r[3]);
    const double rms = std::sqrt(sum / rows.size());
    std::printf("%-14s rectified vertical disparity %.4f px RMS over %zu points\n", name.c_str(),
                rms, rows.size());
    EXPECT_LT(rms, 0.05) << name;
  }
}

// A pair of rendered images of one moment, rectified with orthocal's models: both written, and the
// board's corners, detected in the two source images, on one row of the rectified pair.
TEST_F(RigCommand, RectifiesARenderedPairAndChecksItsCornersRows) {
  ASSERT_EQ(run_->exit_code, 0) << run_->err;
  const orthocal::sim::Scene first = orthocal::RigReference(30, 11);
  const orthocal::sim::Scene second = orthocal::RigSecond(first, orthocal::RigTruth());
  const orthocal::target::BoardGeometry board(first.target);
  for (const auto& [scene, name] :
       {std::make_pair(&first, "left.png"), std::make_pair(&second, "right.png")}) {
    const orthocal::sim::CameraTruth truth(orthocal::sim::SceneForView(*scene, 4));
    const cv::Mat image = orthocal::sim::ExposeImage(
        truth, orthocal::sim::RenderReflectance(truth, board, 1.0, false), 1.0, 99);
    ASSERT_TRUE(cv::imwrite(At(name), image));
  }
  // The rig was calibrated from corners without a board spec: the board is given to check on.
  std::ofstream(At("grid.json")) << orthocal::target::ToJson(first.target);
  const auto r =
      RunOrthocal("undistort " + At("rig.json") + " --rectify " + At("left.png") + " " +
                  At("right.png") + " -o " + At("rectified") + " --target " + At("grid.json"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(fs::exists(At("rectified/left/left_rectified.png")));
  EXPECT_TRUE(fs::exists(At("rectified/right/right_rectified.png")));
  const size_t at = r.out.find("px RMS, ");
  ASSERT_NE(at, std::string::npos) << r.out;
  const double median = std::stod(r.out.substr(at + 8));
  std::printf("%s", r.out.c_str());
  // The two detections' errors and the rig's: the median of the corners' vertical disparity. (The
  // RMS, 0.23 px, is one corner's: in this view's far corner, seen small and at a slant, the
  // detector puts two corners 1.4 px off the truth.)
  EXPECT_LT(median, 0.1);
  // Pairs come in twos.
  const auto odd = RunOrthocal("undistort " + At("rig.json") + " --rectify " + At("left.png") +
                               " -o " + At("rectified"));
  EXPECT_EQ(odd.exit_code, 2);
  EXPECT_THAT(odd.err, HasSubstr("takes the images in pairs"));
}

// The Python module (build/python) on the rig: its extrinsics and its second camera's model put
// a point of the first camera's frame where orthocal's C++ does.
TEST_F(RigCommand, ThePythonModuleReadsTheRig) {
  ASSERT_EQ(run_->exit_code, 0) << run_->err;
  const fs::path module_dir = fs::path(ORTHOCAL_BINARY).parent_path() / "python";
  if (!fs::exists(module_dir))
    GTEST_SKIP() << "the Python module was not built (pybind11-dev and python3-dev missing at "
                    "configure time)";
  if (std::system("/usr/bin/python3 -c 'import numpy' > /dev/null 2>&1") != 0)
    GTEST_SKIP() << "python3-numpy is not installed";
  const orthocal::model::RigModel rig = orthocal::model::LoadRigCalibration(At("rig.json"));
  const SharedPoints s = Shared(rig);
  {
    std::ofstream p(At("points.csv"));
    p.precision(17);
    p << "x,y,z\n";
    for (const Eigen::Vector3d& q : s.points) p << q.x() << "," << q.y() << "," << q.z() << "\n";
  }
  const std::string run = "PYTHONPATH=" + module_dir.string() + " /usr/bin/python3 " +
                          std::string(ORTHOCAL_SOURCE_DIR) + "/tests/python/rig_check.py " +
                          At("rig.json") + " " + dir_->string() + " > " + At("py.out") + " 2>&1";
  ASSERT_EQ(std::system(run.c_str()), 0) << ReadWholeFile(At("py.out"));
  const orthocal::io::TextTable t = orthocal::io::ReadTextTable(At("py_right.csv"), ',');
  ASSERT_EQ(t.rows.size(), s.right.size());
  double worst = 0;
  for (size_t i = 0; i < t.rows.size(); ++i) {
    const Eigen::Vector2d got(std::stod(t.rows[i][0]), std::stod(t.rows[i][1]));
    worst = std::max(worst, (got - s.right[i]).norm());
  }
  EXPECT_LT(worst, 1e-8);
}

// compare on the rig: folded by moment, each camera's pose carried into the other. The lenses are
// Brown–Conrady, OpenCV's 5-coefficient model exactly, so every method is near the corners' noise
// (0.05 px a coordinate: about 0.07 px from the other camera's corners, and its pose's error);
// orthocal's rig is scored beside them on the same held-out moments.
TEST_F(RigCommand, CompareScoresHeldOutMomentsAcrossTheCameras) {
  ASSERT_EQ(run_->exit_code, 0) << run_->err;
  const auto r = RunOrthocal("compare " + At("rig.csv") + " --image-size 752x480 --folds 3 --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json j = nlohmann::json::parse(r.out);
  EXPECT_TRUE(j.at("rig").get<bool>());
  EXPECT_EQ(j.at("cameras"), 2);
  EXPECT_EQ(j.at("views"), 30);
  std::map<std::string, double> held;
  for (const auto& row : j.at("rows")) {
    ASSERT_FALSE(row.contains("error")) << row.dump();
    held[row.at("method")] = row.at("heldout_rms").get<double>();
    EXPECT_GT(row.at("heldout_points").get<int>(), 3000) << row.dump();
    std::printf("%-16s held-out %.4f px\n", row.at("method").get<std::string>().c_str(),
                held[row.at("method")]);
  }
  // mrcal's row where Debian's python3 has mrcal (its board mode holds a Kalibr grid's corners as
  // nodes of a grid a tenth of a tag apart).
  const bool mrcal = std::system("/usr/bin/python3 -c 'import mrcal, cv2' > /dev/null 2>&1") == 0;
  ASSERT_EQ(held.size(), mrcal ? 4u : 3u);
  if (!mrcal) std::printf("python3-mrcal is not installed: no mrcal row\n");
  for (const auto& [method, rms] : held) {
    EXPECT_GT(rms, 0.05) << method;  // no method can beat the corners' own noise
    EXPECT_LT(rms, 0.1) << method;
  }
  EXPECT_LT(held.at("orthocal-rig"),
            1.1 * std::min(held.at("opencv-stereo-5"), held.at("opencv-stereo-8")));
}

TEST_F(RigCommand, RefusesWhatARigCannotBe) {
  ASSERT_EQ(run_->exit_code, 0) << run_->err;
  // A row without its camera.
  {
    std::ofstream f(At("holes.csv"));
    f << "camera,image,board_x,board_y,board_z,pixel_x,pixel_y\n"
         "left,a,0,0,0,10,10\n"
         ",a,0.1,0,0,20,10\n";
  }
  auto r = RunOrthocal("calibrate " + At("holes.csv") + " --image-size 752x480 -o " + At("x.json"));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("holes.csv:3: the camera is empty"));
  // Two images of one camera at one moment (their names differ only in the folder).
  {
    std::ofstream f(At("twice.csv"));
    f << "camera,image,board_x,board_y,board_z,pixel_x,pixel_y\n"
         "left,a/0001.png,0,0,0,10,10\n"
         "left,b/0001.png,0,0,0,11,10\n";
  }
  r = RunOrthocal("calibrate " + At("twice.csv") + " --image-size 752x480 -o " + At("x.json"));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("camera left has two images of moment '0001'"));
  // The commands that take one camera need it named.
  r = RunOrthocal("export " + At("rig.json") + " --format maps -o " + At("maps.npy"));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("is a rig of the cameras left, right; choose one with --camera"));
  r = RunOrthocal("export " + At("rig.json") + " --camera middle --format opencv -o " +
                  At("m.yml"));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err,
              HasSubstr("--camera middle: " + At("rig.json") + " has the cameras left, right"));
  r = RunOrthocal("calibrate " + At("rig.csv") + " --image-size 752x480 --reference middle -o " +
                  At("x.json"));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("--reference middle: the rig's cameras are left, right"));
  EXPECT_FALSE(fs::exists(At("x.json")));
}

}  // namespace
