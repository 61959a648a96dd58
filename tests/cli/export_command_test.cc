// orthocal export as a user runs it: a camera calibrated from simulated corners of a Brown–Conrady
// lens, exported to every format and read back by each consumer's own reader (OpenCV's FileStorage
// here; python3-opencv, python3-yaml and python3-mrcal in tests/interop/read_exports.py), against
// orthocal's own projection and the simulator's truth.
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "cli/cli_runner.h"
#include "orthocal/interop/camera_export.h"
#include "orthocal/model/calibration_file.h"
#include "orthocal/sim/camera_model.h"
#include "orthocal/sim/scene.h"
#include "support/brown_scene.h"
#include "support/camera_truth.h"
#include "support/yac_corners.h"

namespace {

namespace fs = std::filesystem;
using ::orthocal::testing::ReadWholeFile;
using ::orthocal::testing::RunOrthocal;
using ::testing::HasSubstr;

// The simulated camera's truth, from the scene the fixture simulates.
orthocal::sim::CameraModel Truth() {
  return orthocal::sim::ParseScene(orthocal::BrownSceneJson(2, 1), "brown", ".").camera;
}

class ExportCommand : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ =
        new fs::path(fs::path(::testing::TempDir()) / ("export_cli_" + std::to_string(getpid())));
    fs::remove_all(*dir_);
    fs::create_directories(*dir_);
    std::ofstream(*dir_ / "scene.json") << orthocal::BrownSceneJson(12, 303);
    auto r = RunOrthocal("simulate " + (*dir_ / "scene.json").string() + " -o " +
                         (*dir_ / "sim").string() + " --corners 0.05 --no-images");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    r = RunOrthocal("calibrate " + (*dir_ / "sim" / "corners.csv").string() +
                    " --image-size 800x600 -o " + Calib());
    ASSERT_EQ(r.exit_code, 0) << r.err;
  }
  static void TearDownTestSuite() {
    fs::remove_all(*dir_);
    delete dir_;
  }
  static std::string Calib() { return (*dir_ / "calib.json").string(); }
  static std::string At(const std::string& name) { return (*dir_ / name).string(); }
  static fs::path* dir_;
};
fs::path* ExportCommand::dir_ = nullptr;

// The covered grid pixels of the calibration, 10 px apart, and their rays by orthocal.
struct Reference {
  std::vector<Eigen::Vector2d> pixels;
  std::vector<Eigen::Vector3d> rays;
};
Reference CoveredReference(const orthocal::model::CameraModel& m) {
  Reference r;
  for (double y = 3; y < m.height; y += 10) {
    for (double x = 3; x < m.width; x += 10) {
      const Eigen::Vector2d p(x, y);
      if (!m.Covered(p)) continue;
      const auto ray = m.Unproject(p, m.DefaultLevel());
      if (!ray) continue;
      r.pixels.push_back(p);
      r.rays.push_back(*ray);
    }
  }
  return r;
}

std::vector<Eigen::Vector2d> ReadPixels(const std::string& path) {
  std::ifstream f(path);
  std::string line;
  std::getline(f, line);
  std::vector<Eigen::Vector2d> out;
  while (std::getline(f, line)) {
    std::istringstream s(line);
    double x = 0, y = 0;
    char comma = 0;
    s >> x >> comma >> y;
    out.emplace_back(x, y);
  }
  return out;
}

// The figure the export printed: "<rms> px RMS, <max> px max" of its summary line.
double PrintedRms(const std::string& out) {
  const size_t at = out.find(" px RMS, ", out.find("orthocal export:"));
  if (at == std::string::npos) return NAN;
  const size_t begin = out.rfind(' ', at - 1) + 1;
  return std::stod(out.substr(begin, at - begin));
}

TEST_F(ExportCommand, TheOpenCvExportReproducesTheTruthAndReadsBackInFileStorage) {
  const auto r = RunOrthocal("export " + Calib() + " --format opencv -o " + At("camera.yml"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("wrote " + At("camera.yml")));
  EXPECT_THAT(r.out, HasSubstr("chose opencv-5"));  // the lens's own model, the simplest that fits
  const double printed = PrintedRms(r.out);
  EXPECT_LT(printed, 0.02);  // about orthocal's own error against the truth
  cv::FileStorage fs(At("camera.yml"), cv::FileStorage::READ);
  ASSERT_TRUE(fs.isOpened());
  cv::Mat k, d;
  fs["camera_matrix"] >> k;
  fs["distortion_coefficients"] >> d;
  EXPECT_EQ(static_cast<int>(fs["image_width"]), 800);
  EXPECT_EQ(static_cast<int>(fs["image_height"]), 600);
  EXPECT_NEAR(static_cast<double>(fs["approximation_rms_px"]), printed, 1e-4);
  ASSERT_EQ(k.size(), cv::Size(3, 3));
  ASSERT_EQ(d.total(), 5u);
  auto project = [&](const Eigen::Vector3d& p) -> std::optional<Eigen::Vector2d> {
    std::vector<cv::Point3d> in = {{p.x(), p.y(), p.z()}};
    std::vector<cv::Point2d> out;
    cv::projectPoints(in, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), k, d, out);
    return Eigen::Vector2d(out[0].x, out[0].y);
  };
  const orthocal::model::CameraModel m = orthocal::model::LoadCameraCalibration(Calib());
  const orthocal::TruthError e = orthocal::ProjectionErrorAgainstTruth(
      project, [&](const Eigen::Vector2d& p) { return m.Covered(p); }, Truth(), 8.0);
  EXPECT_GT(e.points, 2000);
  EXPECT_LE(e.rms, 0.05) << "max " << e.max;  // the target
  const orthocal::TruthError own = orthocal::ProjectionErrorAgainstTruth(m, Truth());
  std::printf(
      "OpenCV export against the truth: %.4f px RMS (max %.4f) over %d pixels; orthocal's own %.4f "
      "px RMS; "
      "export against orthocal %.4f px RMS\n",
      e.rms, e.max, e.points, own.rms, printed);
}

TEST_F(ExportCommand, EveryFormatReadsBackInItsConsumerAsOrthocalProjects) {
  for (const std::string& a :
       {"--format opencv -o " + At("camera.yml"), "--format kalibr -o " + At("camchain.yaml"),
        "--format ros -o " + At("camera_info.yaml"),
        "--format mrcal -o " + At("camera.cameramodel"), "--format maps -o " + At("maps.npy"),
        "--format maps -o " + At("maps.yml")}) {
    const auto r = RunOrthocal("export " + Calib() + " " + a);
    ASSERT_EQ(r.exit_code, 0) << a << ": " << r.err;
  }
  if (std::system("/usr/bin/python3 -c 'import cv2, yaml, numpy' > /dev/null 2>&1") != 0) {
    GTEST_SKIP() << "python3-opencv, python3-yaml or python3-numpy is not installed: the exports "
                    "were written but "
                    "not read back by their consumers";
  }
  const orthocal::model::CameraModel m = orthocal::model::LoadCameraCalibration(Calib());
  const Reference ref = CoveredReference(m);
  ASSERT_GT(ref.pixels.size(), 1500u);
  {
    std::ofstream f(At("rays.csv"));
    f << "ray_x,ray_y,ray_z\n";
    f.precision(17);
    for (const Eigen::Vector3d& ray : ref.rays)
      f << ray.x() << "," << ray.y() << "," << ray.z() << "\n";
  }
  cv::Mat frame(600, 800, CV_8UC1);
  cv::randu(frame, 0, 255);
  cv::GaussianBlur(frame, frame, cv::Size(0, 0), 2.0);
  cv::imwrite(At("frame.png"), frame);
  ASSERT_EQ(std::system(("/usr/bin/python3 " + std::string(ORTHOCAL_SOURCE_DIR) +
                         "/tests/interop/read_exports.py " + dir_->string() + " > " +
                         At("read.out") + " 2>&1")
                            .c_str()),
            0)
      << ReadWholeFile(At("read.out"));
  // Each consumer's projection of orthocal's rays: where orthocal puts them, to within the
  // export's own stated figures (RMS, with room for the reference grid being another grid).
  if (std::system("/usr/bin/python3 -c 'import camera_calibration_parsers' > /dev/null 2>&1") ==
      0) {
    EXPECT_THAT(ReadWholeFile(At("read.out")),
                HasSubstr("camera_info.yaml read by ROS's camera_calibration_parsers"));
  } else {
    std::printf(
        "python3-camera-calibration-parsers is not installed: camera_info.yaml was read as YAML\n");
  }
  const bool have_mrcal = std::system("/usr/bin/python3 -c 'import mrcal' > /dev/null 2>&1") == 0;
  for (const std::string name :
       {"camera.yml", "camchain.yaml", "camera_info.yaml", "camera.cameramodel"}) {
    if (name == "camera.cameramodel" && !have_mrcal) {
      std::printf("python3-mrcal is not installed: the .cameramodel was not read back\n");
      continue;
    }
    const std::vector<Eigen::Vector2d> px = ReadPixels(At(name + ".pixels.csv"));
    ASSERT_EQ(px.size(), ref.pixels.size()) << name;
    double sum = 0, worst = 0;
    for (size_t i = 0; i < px.size(); ++i) {
      const double e = (px[i] - ref.pixels[i]).norm();
      sum += e * e;
      worst = std::max(worst, e);
    }
    const double rms = std::sqrt(sum / px.size());
    EXPECT_LT(rms, 0.02) << name << " max " << worst;
    std::printf(
        "%-20s read back by its consumer: %.4f px RMS, %.4f px max from orthocal's projection\n",
        name.c_str(), rms, worst);
  }
  // The maps: cv2.remap with the .npy and with the yml gives what cv::remap gives with
  // orthocal's own undistorter maps.
  const orthocal::interop::RemapMaps maps =
      orthocal::interop::CameraRemapMaps(m, 0.0, m.DefaultLevel());
  cv::Mat expected;
  cv::remap(frame, expected, maps.map_x, maps.map_y, cv::INTER_LINEAR);
  for (const std::string name : {"remapped_npy.png", "remapped_yml.png"}) {
    const cv::Mat got = cv::imread(At(name), cv::IMREAD_UNCHANGED);
    ASSERT_EQ(got.size(), expected.size()) << name;
    cv::Mat diff;
    cv::absdiff(got, expected, diff);
    double worst = 0;
    cv::minMaxLoc(diff, nullptr, &worst);
    EXPECT_LE(worst, 1.0) << name;
  }
}

TEST_F(ExportCommand, AModelTooFarFromOrthocalsIsRefusedUnlessForced) {
  const std::string out = At("refused.yml");
  const auto r = RunOrthocal(
      "export " + Calib() + " --format opencv --model opencv-radtan-4 --max-rms 0.00001 -o " + out);
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("beyond --max-rms"));
  EXPECT_THAT(r.err, HasSubstr("--force"));
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1);
  EXPECT_FALSE(fs::exists(out));
  const auto forced =
      RunOrthocal("export " + Calib() +
                  " --format opencv --model opencv-radtan-4 --max-rms 0.00001 --force -o " + out);
  EXPECT_EQ(forced.exit_code, 0) << forced.err;
  EXPECT_THAT(forced.out, HasSubstr("written because of --force"));
  EXPECT_TRUE(fs::exists(out));
  // A model a format cannot hold, and a plane model's classical export, are refused with a way out.
  const auto kalibr = RunOrthocal("export " + Calib() +
                                  " --format kalibr --model opencv-rational-8 -o " + At("k.yaml"));
  EXPECT_EQ(kalibr.exit_code, 2);
  EXPECT_THAT(kalibr.err, HasSubstr("opencv-radtan-4, opencv-fisheye-4"));
  const auto bad = RunOrthocal("export " + Calib() + " --format matlab -o " + At("m.mat"));
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_THAT(bad.err, HasSubstr("give opencv, kalibr, mrcal, ros or maps"));
}

// A real camera: EuRoC cam0 from yac's corners (../shared/realdata), calibrated and exported for
// OpenCV; the export is within the default threshold and OpenCV reads it back.
TEST(ExportRealCamera, EurocCam0ExportsForOpenCvWithinTheThreshold) {
  const char* root = std::getenv("ORTHOCAL_REALDATA");
  if (!root)
    GTEST_SKIP() << "ORTHOCAL_REALDATA is not set; it names the folder of real third-party data";
  const fs::path dir = fs::path(root) / "yac/cam_april/cam0";
  if (!fs::exists(dir)) GTEST_SKIP() << dir << " does not exist";
  const fs::path out =
      fs::path(::testing::TempDir()) / ("export_euroc_" + std::to_string(getpid()));
  fs::create_directories(out);
  const std::string corners = orthocal::CornersCsvOfYac(dir, "export_euroc_cam0");
  const auto cal = RunOrthocal("calibrate " + corners + " --image-size 752x480 -o " +
                               (out / "calib.json").string());
  ASSERT_EQ(cal.exit_code, 0) << cal.err;
  const auto r = RunOrthocal("export " + (out / "calib.json").string() + " --format opencv -o " +
                             (out / "cam.yml").string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const double rms = PrintedRms(r.out);
  EXPECT_LE(rms, 0.1);
  std::printf("EuRoC cam0 export: %s", r.out.c_str());
  cv::FileStorage fs(out / "cam.yml", cv::FileStorage::READ);
  ASSERT_TRUE(fs.isOpened());
  cv::Mat k, d, w;
  fs["camera_matrix"] >> k;
  fs["distortion_coefficients"] >> d;
  fs["rotation_from_orthocal"] >> w;
  EXPECT_NEAR(static_cast<double>(fs["approximation_rms_px"]), rms, 1e-4);
  // OpenCV's projection of orthocal's rays, in the export's frame, at orthocal's pixels.
  const orthocal::model::CameraModel m =
      orthocal::model::LoadCameraCalibration((out / "calib.json").string());
  const Reference ref = CoveredReference(m);
  ASSERT_GT(ref.pixels.size(), 300u);
  std::vector<cv::Point3d> rays;
  for (const Eigen::Vector3d& ray : ref.rays) rays.emplace_back(ray.x(), ray.y(), ray.z());
  std::vector<cv::Point2d> px;
  cv::projectPoints(rays, w, cv::Vec3d(0, 0, 0), k, d, px);
  double sum = 0;
  for (size_t i = 0; i < px.size(); ++i)
    sum += std::pow(px[i].x - ref.pixels[i].x(), 2) + std::pow(px[i].y - ref.pixels[i].y(), 2);
  EXPECT_LE(std::sqrt(sum / px.size()), 0.12);
  fs::remove_all(out);
}

// "-o -": the data alone on standard output, what was done on standard error, no file named "-".
TEST_F(ExportCommand, DashAsTheOutputIsStandardOutput) {
  const auto r = RunOrthocal("export " + Calib() + " --format ros -o -");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.out.rfind("# Exported by orthocal", 0), 0u) << r.out;
  EXPECT_THAT(r.out, HasSubstr("distortion_model: plumb_bob"));
  EXPECT_THAT(r.err, HasSubstr("wrote standard output"));
  std::ofstream(At("one.csv")) << "x,y,z\n0.1,-0.05,0.3\n";
  const auto m = RunOrthocal("map " + Calib() + " --project " + At("one.csv") + " -o -");
  ASSERT_EQ(m.exit_code, 0) << m.err;
  EXPECT_EQ(m.out.rfind("pixel_x,pixel_y,covered\n", 0), 0u) << m.out;
  EXPECT_EQ(std::count(m.out.begin(), m.out.end(), '\n'), 2);
  EXPECT_THAT(m.err, HasSubstr("1 points camera frame -> pixel; wrote standard output"));
  EXPECT_FALSE(fs::exists("-"));
}

TEST_F(ExportCommand, ThePlaneModelExportsItsMapsOnly) {
  const std::string demo = At("demo_calib.json");
  const auto cal = RunOrthocal("calibrate " + std::string(ORTHOCAL_SOURCE_DIR) +
                               "/testdata/demo/manifest.json -o " + demo);
  ASSERT_EQ(cal.exit_code, 0) << cal.err;
  const auto classical = RunOrthocal("export " + demo + " --format opencv -o " + At("plane.yml"));
  EXPECT_EQ(classical.exit_code, 2);
  EXPECT_THAT(classical.err, HasSubstr("plane model of one board pose"));
  const auto maps = RunOrthocal("export " + demo + " --format maps -o " + At("plane.npy"));
  ASSERT_EQ(maps.exit_code, 0) << maps.err;
  const std::string npy = ReadWholeFile(At("plane.npy"));
  ASSERT_GT(npy.size(), 128u);
  EXPECT_EQ(npy.substr(0, 6), "\x93NUMPY");
  const size_t header =
      static_cast<unsigned char>(npy[8]) + 256u * static_cast<unsigned char>(npy[9]);
  EXPECT_EQ((10 + header) % 64, 0u);
  EXPECT_THAT(npy.substr(10, header), HasSubstr("'shape': (480, 752, 2)"));
  EXPECT_EQ(npy.size(), 10 + header + 480u * 752u * 2u * 4u);
}

// The Python module (build/python, for Debian's python3) on the same calibration and the demo's
// plane model: what orthocal map computes, and ValueErrors with orthocal's messages.
TEST_F(ExportCommand, ThePythonModuleComputesWhatOrthocalMapDoes) {
  const fs::path module_dir = fs::path(ORTHOCAL_BINARY).parent_path() / "python";
  bool built = false;
  for (const auto& e : fs::directory_iterator(module_dir.parent_path()))
    built |= e.path() == module_dir;
  if (!built)
    GTEST_SKIP() << "the Python module was not built (pybind11-dev and python3-dev missing at "
                    "configure time)";
  if (std::system("/usr/bin/python3 -c 'import numpy' > /dev/null 2>&1") != 0)
    GTEST_SKIP() << "python3-numpy is not installed";
  const std::string plane = At("module_plane.json");
  ASSERT_EQ(RunOrthocal("calibrate " + std::string(ORTHOCAL_SOURCE_DIR) +
                        "/testdata/demo/manifest.json -o " + plane)
                .exit_code,
            0);
  std::ofstream(At("points.csv"))
      << "x,y,z\n0.1,-0.05,0.3\n-0.2,0.1,0.35\n0.0,0.0,1.0\n0.05,0.12,0.25\n";
  std::ofstream(At("pixels.csv")) << "pixel_x,pixel_y\n100,500\n400,300\n700.5,120.25\n";
  std::ofstream(At("board.csv"))
      << "board_x,board_y,level\n0.2,0.1,1.0\n0.5,0.4,0.5\n0.1,0.6,0.25\n";
  const std::string run = "cd " + dir_->string() + " && PYTHONPATH=" + module_dir.string() +
                          " /usr/bin/python3 " + std::string(ORTHOCAL_SOURCE_DIR) +
                          "/tests/python/module_check.py " + Calib() + " " + plane + " " +
                          dir_->string() + " > " + At("module.out") + " 2>&1";
  ASSERT_EQ(std::system(run.c_str()), 0) << ReadWholeFile(At("module.out"));
  auto rows = [](const std::string& path, bool header) {
    std::ifstream f(path);
    std::string line;
    if (header) std::getline(f, line);
    std::vector<std::vector<double>> out;
    while (std::getline(f, line)) {
      std::vector<double> v;
      std::istringstream s(line);
      for (std::string cell; std::getline(s, cell, ',');) v.push_back(std::stod(cell));
      out.push_back(v);
    }
    return out;
  };
  struct Case {
    std::string args, python;
    size_t columns;
  };
  for (const Case& c :
       {Case{"map " + Calib() + " --project " + At("points.csv"), "py_project.csv", 2},
        Case{"map " + Calib() + " --unproject " + At("pixels.csv"), "py_unproject.csv", 3},
        Case{"map " + plane + " --forward " + At("board.csv"), "py_forward.csv", 3}}) {
    const auto r = RunOrthocal(c.args + " -o " + At("cli.csv"));
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const auto cli = rows(At("cli.csv"), true), py = rows(At(c.python), false);
    ASSERT_EQ(cli.size(), py.size()) << c.python;
    for (size_t i = 0; i < cli.size(); ++i) {
      for (size_t k = 0; k < c.columns; ++k)
        EXPECT_NEAR(py[i][k], cli[i][k], 1e-9) << c.python << " row " << i;
    }
  }
  // The export the module offers is the one the command writes, byte for byte.
  const auto e = RunOrthocal("export " + Calib() + " --format opencv -o " + At("cli_export.yml"));
  ASSERT_EQ(e.exit_code, 0) << e.err;
  EXPECT_EQ(ReadWholeFile(At("py_export.yml")), ReadWholeFile(At("cli_export.yml")));
  // The inverse of the forward map's pixels and intensities gives the board points back.
  const auto board = rows(At("board.csv"), true), back = rows(At("py_inverse.csv"), false);
  ASSERT_EQ(back.size(), board.size());
  for (size_t i = 0; i < board.size(); ++i) {
    EXPECT_NEAR(back[i][0], board[i][0], 1e-3);
    EXPECT_NEAR(back[i][1], board[i][1], 1e-3);
    EXPECT_NEAR(back[i][2], board[i][2], 0.02);
  }
}

}  // namespace
