#include "orthocal/sim/simulate.h"

#include <filesystem>
#include <fstream>
#include <sstream>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "orthocal/io/atomic_file.h"
#include "test_support.h"

namespace orthocal::sim {
namespace {

namespace fs = std::filesystem;
using ::orthocal::testing::ErrorOf;
using ::testing::HasSubstr;

// A small scene: a 4 x 5 Kalibr grid, a barrel lens, a tilted pose, gamma response, vignetting.
// The base scene with `extra` (", \"key\": value, ...") replacing or adding top-level fields.
std::string SceneText(const std::string& extra = "") {
  nlohmann::json scene = nlohmann::json::parse(R"({
    "target": {"type": "aprilgrid", "family": "tag36h11", "rows": 4, "cols": 5,
               "tag_size": 0.06, "tag_spacing": 0.3, "border_bits": 2, "corner_squares": true},
    "camera": {"width": 400, "height": 300, "fx": 330, "fy": 330, "cx": 201.3, "cy": 148.9,
               "model": "brown_conrady", "k1": -0.25, "k2": 0.06, "p1": 0.0004, "p2": -0.0002},
    "pose": {"distance": 0.5, "rotation_deg": [8, -12, 5]},
    "levels": [0.3, 1.0],
    "vignetting": {"v2": -0.4, "v4": 0.05, "center": [210, 140]},
    "response": {"model": "gamma", "gamma": 2.2, "gain": 230, "dark": 6},
    "supersample": 8})");
  if (!extra.empty()) {
    const nlohmann::json more = nlohmann::json::parse("{" + extra.substr(1) + "}");
    for (const auto& [key, value] : more.items()) scene[key] = value;
  }
  return scene.dump();
}

Scene MakeScene(const std::string& extra = "") {
  return ParseScene(SceneText(extra), "scene.json", ".");
}

TEST(Simulate, RenderedCornersMatchTheTruth) {
  // Independent check of geometry and pixel convention: OpenCV's saddle-point refinement, started
  // half a pixel off, must converge onto the truth's corner at every X-junction.
  const Scene scene = MakeScene();
  const CameraTruth truth(scene);
  const target::BoardGeometry board(scene.target);
  const cv::Mat reflectance = RenderReflectance(truth, board, 1.0, false);
  cv::Mat gray;
  reflectance.convertTo(gray, CV_32F);
  // A mild blur moves no saddle point but takes the edge of cornerSubPix's own discretisation
  // bias, which on unblurred X-junctions reaches 0.08 px even for a frontal pinhole view.
  cv::GaussianBlur(gray, gray, cv::Size(0, 0), 1.0);
  std::vector<cv::Point2f> start, truth_px;
  for (const target::BoardCorner& c : board.corners()) {
    const auto p = truth.PixelOfBoard(Eigen::Vector2d(c.x, c.y), 1.0);
    ASSERT_TRUE(p.has_value());
    truth_px.emplace_back(static_cast<float>(p->x()), static_cast<float>(p->y()));
    start.emplace_back(static_cast<float>(p->x() + 0.4), static_cast<float>(p->y() - 0.3));
  }
  cv::cornerSubPix(gray, start, cv::Size(3, 3), cv::Size(-1, -1),
                   cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 100, 1e-4));
  std::vector<double> errors;
  cv::Point2f mean(0, 0);
  for (size_t i = 0; i < start.size(); ++i) {
    errors.push_back(cv::norm(start[i] - truth_px[i]));
    mean += (start[i] - truth_px[i]) / static_cast<float>(start.size());
  }
  // No systematic offset: a half-pixel convention slip would show here as 0.5.
  EXPECT_LT(cv::norm(mean), 0.01);
  std::sort(errors.begin(), errors.end());
  EXPECT_LT(errors[errors.size() / 2], 0.05);
  EXPECT_LT(errors.back(), 0.15);
}

TEST(Simulate, FrontalEdgesSitExactlyWhereTheTruthPutsThem) {
  // A frontal pinhole view maps the board affinely, so a tag's left edge is a vertical line at
  // the truth's u. Each pixel's black fraction is its area right of the line (pixel j covers
  // [j − ½, j + ½]), so the edge is at j_last + ½ − Σ black fractions along a row.
  Scene scene = MakeScene();
  scene.camera.distortion = CameraModel::Distortion::kNone;
  scene.rotation_deg.setZero();
  const CameraTruth truth(scene);
  const target::BoardGeometry board(scene.target);
  const cv::Mat r = RenderReflectance(truth, board, 1.0, false);
  const double black = scene.black_reflectance;
  for (int id : {6, 7, 13}) {
    const auto top =
        truth.PixelOfBoard(Eigen::Vector2d(board.Corner(id, 3).x, board.Corner(id, 3).y), 1.0);
    const auto bottom =
        truth.PixelOfBoard(Eigen::Vector2d(board.Corner(id, 0).x, board.Corner(id, 0).y), 1.0);
    const double edge = top->x();
    ASSERT_NEAR(edge, bottom->x(), 1e-9);
    double sum = 0.0;
    int rows = 0;
    // Rows well inside the tag's 2-cell black border band, away from its corners.
    for (int v = static_cast<int>(top->y()) + 3; v <= static_cast<int>(bottom->y()) - 3;
         ++v, ++rows) {
      const int last = static_cast<int>(std::floor(edge)) + 3;  // inside the black border
      double fraction = 0.0;
      for (int u = last - 6; u <= last; ++u) fraction += (1.0 - r.at<double>(v, u)) / (1.0 - black);
      sum += last + 0.5 - fraction;
    }
    // 8 x 8 jittered samples per pixel, averaged over ~30 rows: a few thousandths of a pixel.
    EXPECT_NEAR(sum / rows, edge, 0.01) << "tag " << id;
  }
}

TEST(Simulate, ForwardThenInverseIsTheIdentity) {
  for (const std::string& extra :
       {std::string(""), std::string(R"(, "shift_per_level": [0.8, -0.3])")}) {
    const Scene scene = MakeScene(extra);
    const CameraTruth truth(scene);
    double worst_x = 0, worst_z = 0;
    for (double bx = 0.0; bx <= 0.37; bx += 0.0123) {
      for (double by = 0.0; by <= 0.29; by += 0.0171) {
        for (double level : {0.3, 0.55, 1.0}) {
          const Eigen::Vector3d x(bx, by, level);
          const auto z = truth.Forward(x);
          ASSERT_TRUE(z.has_value());
          const auto back = truth.Inverse(*z);
          ASSERT_TRUE(back.has_value());
          worst_x = std::max(worst_x, (*back - x).cwiseAbs().maxCoeff());
          worst_z = std::max(worst_z, (*truth.Forward(*back) - *z).cwiseAbs().maxCoeff());
        }
      }
    }
    EXPECT_LT(worst_x, 1e-9);
    EXPECT_LT(worst_z, 1e-9);
  }
  const PaperSensorTruth paper;
  const Eigen::Vector3d x(0.7, -0.4, 0.5);
  EXPECT_LT((*paper.Inverse(*paper.Forward(x)) - x).norm(), 1e-9);
}

TEST(Simulate, FlatsGiveTheDocumentedIntensity) {
  const Scene scene = MakeScene();
  const CameraTruth truth(scene);
  const target::BoardGeometry board(scene.target);
  const cv::Mat flat = ExposeImage(truth, RenderReflectance(truth, board, 0.5, true), 0.5, 1);
  double worst = 0.0;
  for (int v = 0; v < flat.rows; ++v) {
    for (int u = 0; u < flat.cols; ++u) {
      // DN = dark + gain · (level · V)^(1/gamma), V = 1 − 0.4ρ² + 0.05ρ⁴ about (210, 140).
      const double rho2 = (std::pow(u - 210.0, 2) + std::pow(v - 140.0, 2)) /
                          std::pow(0.5 * std::hypot(400, 300), 2);
      const double expected =
          6.0 + 230.0 * std::pow(0.5 * (1 - 0.4 * rho2 + 0.05 * rho2 * rho2), 1 / 2.2);
      worst = std::max(worst, std::abs(flat.at<uchar>(v, u) - expected));
    }
  }
  EXPECT_LE(worst, 0.5 + 1e-9);  // quantisation only
}

TEST(Simulate, NoiseHasTheStatedSpread) {
  const Scene scene = MakeScene(R"(, "noise": {"read": 2.0, "electrons_per_dn": 5.0, "seed": 3})");
  const CameraTruth truth(scene);
  const target::BoardGeometry board(scene.target);
  const cv::Mat reflectance = RenderReflectance(truth, board, 1.0, true);
  const cv::Mat flat = ExposeImage(truth, reflectance, 1.0, 11);
  double sum2 = 0, expected = 0;
  for (int v = 0; v < flat.rows; ++v) {
    for (int u = 0; u < flat.cols; ++u) {
      const double mean = truth.Response(truth.Vignetting(Eigen::Vector2d(u, v)));
      sum2 += std::pow(flat.at<uchar>(v, u) - mean, 2);
      expected += 4.0 + (mean - 6.0) / 5.0 + 1.0 / 12.0;  // read² + shot + rounding
    }
  }
  EXPECT_NEAR(std::sqrt(sum2 / expected), 1.0, 0.02);  // 120 000 pixels: 0.2 % standard error
}

std::map<std::string, std::string> ReadTree(const fs::path& dir) {
  std::map<std::string, std::string> files;
  for (const auto& e : fs::recursive_directory_iterator(dir)) {
    if (e.is_regular_file())
      files[fs::relative(e.path(), dir).string()] = io::ReadFile(e.path().string());
  }
  return files;
}

TEST(Simulate, SameSeedSameBytes) {
  Scene scene = MakeScene(
      R"(, "noise": {"read": 1.5, "electrons_per_dn": 4, "seed": 9}, "blur_sigma": 0.7, "repeats": 2)");
  scene.supersample = 2;
  const fs::path root = fs::path(::testing::TempDir()) / "simulate_determinism";
  fs::remove_all(root);
  const SimulationOutput a = Simulate(scene, (root / "a").string());
  Simulate(scene, (root / "b").string());
  scene.seed = 10;
  Simulate(scene, (root / "c").string());
  EXPECT_EQ(a.captures, 4);
  EXPECT_EQ(a.flats, 3);  // two levels and the dark frame
  const auto fa = ReadTree(root / "a"), fb = ReadTree(root / "b"), fc = ReadTree(root / "c");
  ASSERT_EQ(fa.size(), 9u);
  EXPECT_EQ(fa, fb);
  EXPECT_NE(fa.at("captures/level_1_1.png"), fc.at("captures/level_1_1.png"));
  // Two repeats differ in their noise.
  EXPECT_NE(fa.at("captures/level_1_1.png"), fa.at("captures/level_1_2.png"));
  // The manifest is the contract format.
  const auto manifest = nlohmann::json::parse(fa.at("manifest.json"));
  EXPECT_EQ(manifest["captures"].size(), 4u);
  EXPECT_EQ(manifest["captures"][0]["level"].get<double>(), 0.3);
  EXPECT_EQ(manifest["target"]["rows"].get<int>(), 4);
  EXPECT_EQ(manifest["flats"].back()["image"].get<std::string>(), "flats/dark.png");
  const auto truth = nlohmann::json::parse(fa.at("truth.json"));
  EXPECT_EQ(truth["points"].size(), 2u * 80u);
  const cv::Mat image =
      cv::imread((root / "a/captures/level_1_1.png").string(), cv::IMREAD_UNCHANGED);
  EXPECT_EQ(image.type(), CV_8UC1);
  EXPECT_EQ(image.cols, 400);
}

TEST(Simulate, SixteenBitImages) {
  Scene scene = MakeScene(R"(, "bit_depth": 16, "response": {"gain": 60000, "dark": 400})");
  const CameraTruth truth(scene);
  const target::BoardGeometry board(scene.target);
  const cv::Mat image = ExposeImage(truth, RenderReflectance(truth, board, 1.0, true), 1.0, 1);
  EXPECT_EQ(image.type(), CV_16UC1);
  double hi;
  cv::minMaxLoc(image, nullptr, &hi);
  EXPECT_GT(hi, 50000);
}

TEST(Simulate, RejectionsNameTheField) {
  auto error = [](const std::string& extra) { return ErrorOf([&] { MakeScene(extra); }); };
  EXPECT_THAT(error(R"(, "bit_depth": 12)"), HasSubstr("scene.json.bit_depth must be 8 or 16"));
  EXPECT_THAT(error(R"(, "levels": [])"),
              HasSubstr("scene.json.levels must list at least one level"));
  EXPECT_THAT(error(R"(, "levels": [0.5, -1])"), HasSubstr("relative radiances"));
  EXPECT_THAT(error(R"(, "blur": 1)"), HasSubstr("unknown field 'blur'"));
  EXPECT_THAT(error(R"(, "response": {"model": "log"})"), HasSubstr("must be gamma or polynomial"));
  EXPECT_THAT(error(R"(, "response": {"model": "polynomial"})"),
              HasSubstr("coefficients is required"));
  EXPECT_THAT(error(R"(, "noise": {"read": -1})"), HasSubstr("scene.json.noise.read must be >= 0"));
  EXPECT_THAT(error(R"(, "repeats": 0)"), HasSubstr("repeats must be 1..100"));
  EXPECT_THAT(error(R"(, "shift_per_level": [1])"), HasSubstr("must be a list of 2 numbers"));
  EXPECT_THAT(ErrorOf([] { ParseScene(R"({"type": "camera"})", "s.json", "."); }),
              HasSubstr("missing 'target'"));
  EXPECT_THAT(ErrorOf([] { ParseScene(R"({"type": "movie"})", "s.json", "."); }),
              HasSubstr("must be \"camera\" or \"paper_sensor\""));
  EXPECT_THAT(ErrorOf([] { ParseScene("{", "s.json", "."); }), HasSubstr("not valid JSON"));
  EXPECT_THAT(ErrorOf([] {
                ParseScene(
                    R"({"target": {"rows": 2, "cols": 2, "tag_size": 0.1, "tag_spacing": 0.3},
                               "camera": {"width": 100, "height": 100, "fx": 100, "model": "fisheye"}})",
                    "s.json", ".");
              }),
              HasSubstr("must be pinhole, brown_conrady, kannala_brandt or stereographic"));
  EXPECT_THAT(ErrorOf([] {
                ParseScene(R"({"target": {"rows": 2, "cols": 2, "tag_size": 0.1, "tag_spacing": -1},
                               "camera": {"width": 100, "height": 100, "fx": 100}})",
                           "s.json", ".");
              }),
              HasSubstr("tag_spacing must be > 0"));
}

TEST(Simulate, PaperSensorSharesThePath) {
  const Scene scene = ParseScene(
      R"({"type": "paper_sensor", "sigma": 0.04, "cycles": 2, "seed": 5})", "p.json", ".");
  const fs::path dir = fs::path(::testing::TempDir()) / "simulate_paper";
  const SimulationOutput out = Simulate(scene, dir.string());
  EXPECT_EQ(out.points, 75);
  const std::string csv = io::ReadFile((dir / "observations.csv").string());
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 1 + 150);
  EXPECT_EQ(csv.rfind("board_x,board_y,level,pixel_x,pixel_y,intensity\n", 0), 0u);
}

}  // namespace
}  // namespace orthocal::sim

namespace orthocal::sim {
namespace {

TEST(Simulate, CommittedDemoDataIsWhatTheSceneRenders) {
  const fs::path demo = fs::path(ORTHOCAL_SOURCE_DIR) / "testdata/demo";
  const fs::path out = fs::path(::testing::TempDir()) / "demo_regenerated";
  fs::remove_all(out);
  const SimulationOutput o = Simulate(LoadScene((demo / "scene.json").string()), out.string());
  ASSERT_EQ(o.files.size(), 12u);
  for (const std::string& file : o.files) {
    const fs::path relative = fs::relative(file, out);
    EXPECT_EQ(io::ReadFile(file), io::ReadFile((demo / relative).string()))
        << relative
        << " differs: regenerate with ./build/orthocal simulate testdata/demo/scene.json -o "
           "testdata/demo";
  }
}

}  // namespace
}  // namespace orthocal::sim
