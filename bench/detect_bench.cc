// Detection speed on a 1280 x 960 8-bit image: orthocal's whole per-image work (libapriltag,
// checks, second pass, subpixel refinement, flat sampling) against libapriltag's bare detection
// of the same image in the same process; and on a chessboard frame (9 x 6 inner corners through
// a fisheye), orthocal's chessboard detection (OpenCV's quadrilateral search, then orthocal's
// refinement and check of every corner) against OpenCV's sample's findChessboardCorners +
// cornerSubPix; and on a ChArUco frame (8 x 6 squares through the same fisheye), orthocal's
// (OpenCV's marker detection, then orthocal's placing, refinement and check of every corner)
// against OpenCV's detectMarkers + interpolateCornersCharuco. docs/performance.md records the
// ratios.
#include <cstdint>
#include <cstdio>
#include <string>

#include <benchmark/benchmark.h>
#include <opencv2/aruco/charuco.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include "bench_ratios.h"
#include "orthocal/detect/board_detector.h"
#include "orthocal/detect/charuco_detector.h"
#include "orthocal/detect/chessboard_detector.h"
#include "orthocal/sim/scene.h"
#include "orthocal/sim/simulate.h"

namespace orthocal {
namespace {

struct Frame {
  sim::Scene scene;
  cv::Mat image, flat;
};

// One image of the scene at level 1: the board (`flat` false) or its flat field, with the
// scene's noise drawn from `seed`.
cv::Mat RenderFrame(const sim::Scene& scene, bool flat, std::uint64_t seed) {
  const sim::CameraTruth truth(scene);
  const target::BoardGeometry board(scene.target);
  return sim::ExposeImage(truth, sim::RenderReflectance(truth, board, 1.0, flat), 1.0, seed);
}

const Frame& TheFrame() {
  static const Frame f = [] {
    Frame f;
    f.scene = sim::ParseScene(R"({
      "target": {"type": "aprilgrid", "rows": 6, "cols": 6, "tag_size": 0.088, "tag_spacing": 0.3},
      "camera": {"width": 1280, "height": 960, "fx": 900, "model": "brown_conrady", "k1": -0.2, "k2": 0.05},
      "pose": {"distance": 0.9, "rotation_deg": [12, -10, 4]},
      "levels": [1.0], "vignetting": {"v2": -0.3},
      "response": {"model": "gamma", "gamma": 2.2, "gain": 220, "dark": 6},
      "noise": {"read": 1.5, "electrons_per_dn": 5, "seed": 3}, "blur_sigma": 0.7, "supersample": 2})",
                              "bench", ".");
    f.image = RenderFrame(f.scene, false, 1);
    f.flat = RenderFrame(f.scene, true, 2);
    return f;
  }();
  return f;
}

const detect::BoardDetector& Detector() {
  static const detect::BoardDetector d{target::BoardGeometry(TheFrame().scene.target)};
  return d;
}

void BM_LibapriltagBare(benchmark::State& state) {
  const Frame& f = TheFrame();
  for (auto _ : state) benchmark::DoNotOptimize(Detector().DetectRaw(f.image, 1.0, true));
}
BENCHMARK(BM_LibapriltagBare)->Name("Detect/libapriltag_bare")->Unit(benchmark::kMillisecond);

void BM_OrthocalFull(benchmark::State& state) {
  const Frame& f = TheFrame();
  for (auto _ : state) {
    detect::ImageDetection d = Detector().Detect(f.image);
    int excluded = 0;
    for (detect::DetectedCorner& c : d.corners)
      c.intensity = detect::SampleFlat(f.flat, c.pixel_x, c.pixel_y, &excluded);
    benchmark::DoNotOptimize(d);
  }
}
BENCHMARK(BM_OrthocalFull)->Name("Detect/orthocal_full")->Unit(benchmark::kMillisecond);

struct ChessboardFrame {
  sim::Scene scene;
  cv::Mat image;
};

// A fisheye frame of `target` (a chessboard or ChArUco board about 0.5 x 0.35 m).
ChessboardFrame FisheyeFrame(const std::string& target) {
  ChessboardFrame f;
  f.scene = sim::ParseScene(R"({
      "target": )" + target + R"(,
      "camera": {"width": 1280, "height": 960, "fx": 420, "cx": 641, "cy": 479,
                 "model": "kannala_brandt", "k1": 0.02, "k2": -0.01, "k3": 0.004, "k4": -0.001},
      "pose": {"distance": 0.55, "rotation_deg": [20, -15, 8]},
      "levels": [1.0], "vignetting": {"v2": -0.3},
      "response": {"model": "gamma", "gamma": 2.2, "gain": 220, "dark": 6},
      "noise": {"read": 1.5, "electrons_per_dn": 5, "seed": 4}, "blur_sigma": 0.8, "supersample": 2})",
                            "bench", ".");
  f.image = RenderFrame(f.scene, false, 5);
  return f;
}

const ChessboardFrame& TheChessboard() {
  static const ChessboardFrame f =
      FisheyeFrame(R"({"type": "chessboard", "cols": 9, "rows": 6, "square": 0.05})");
  return f;
}

const ChessboardFrame& TheCharuco() {
  static const ChessboardFrame f =
      FisheyeFrame(R"({"type": "charuco", "squares_x": 8, "squares_y": 6, "square": 0.06,
                       "marker": 0.045, "dictionary": "DICT_4X4_50"})");
  return f;
}

void BM_ChessboardOpenCv(benchmark::State& state) {
  const cv::Mat& image = TheChessboard().image;
  for (auto _ : state) {
    std::vector<cv::Point2f> corners;
    const int flags =
        cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_FAST_CHECK | cv::CALIB_CB_NORMALIZE_IMAGE;
    if (cv::findChessboardCorners(image, cv::Size(9, 6), corners, flags)) {
      cv::cornerSubPix(image, corners, cv::Size(11, 11), cv::Size(-1, -1),
                       cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 30, 0.1));
    }
    benchmark::DoNotOptimize(corners);
  }
}
BENCHMARK(BM_ChessboardOpenCv)
    ->Name("Chessboard/opencv_find_subpix")
    ->Unit(benchmark::kMillisecond);

void BM_ChessboardOrthocal(benchmark::State& state) {
  const ChessboardFrame& f = TheChessboard();
  for (auto _ : state) benchmark::DoNotOptimize(detect::DetectChessboard(f.image, f.scene.target));
}
BENCHMARK(BM_ChessboardOrthocal)->Name("Chessboard/orthocal")->Unit(benchmark::kMillisecond);

void BM_CharucoOpenCv(benchmark::State& state) {
  const cv::Mat& image = TheCharuco().image;
  const cv::Ptr<cv::aruco::Dictionary> dictionary =
      cv::aruco::getPredefinedDictionary(cv::aruco::DICT_4X4_50);
  const cv::Ptr<cv::aruco::CharucoBoard> board =
      cv::aruco::CharucoBoard::create(8, 6, 0.06f, 0.045f, dictionary);
  for (auto _ : state) {
    std::vector<std::vector<cv::Point2f>> markers;
    std::vector<int> ids;
    cv::aruco::detectMarkers(image, dictionary, markers, ids);
    std::vector<cv::Point2f> corners;
    std::vector<int> corner_ids;
    if (!ids.empty())
      cv::aruco::interpolateCornersCharuco(markers, ids, image, board, corners, corner_ids);
    benchmark::DoNotOptimize(corners);
  }
}
BENCHMARK(BM_CharucoOpenCv)->Name("Charuco/opencv_interpolate")->Unit(benchmark::kMillisecond);

void BM_CharucoOrthocal(benchmark::State& state) {
  const ChessboardFrame& f = TheCharuco();
  for (auto _ : state) benchmark::DoNotOptimize(detect::DetectCharuco(f.image, f.scene.target));
}
BENCHMARK(BM_CharucoOrthocal)->Name("Charuco/orthocal")->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace orthocal

int main(int argc, char** argv) {
  const orthocal::detect::ImageDetection d =
      orthocal::Detector().Detect(orthocal::TheFrame().image);
  std::printf("check: orthocal finds %d of 36 tags, libapriltag alone %zu\n", d.tags_detected,
              orthocal::Detector().DetectRaw(orthocal::TheFrame().image, 1.0, true).size());
  // orthocal's corners and its peer's (the spec's `detector` set to `peer`) on a bench frame.
  const auto check = [](const orthocal::ChessboardFrame& f, const char* peer, const char* format,
                        const auto& detect) {
    orthocal::target::TargetSpec theirs = f.scene.target;
    theirs.detector = peer;
    std::printf(format, detect(f.image, f.scene.target).corners.size(),
                detect(f.image, theirs).corners.size());
  };
  check(orthocal::TheChessboard(), "classic",
        "check: orthocal finds %zu of 54 chessboard corners, OpenCV's sample %zu\n",
        orthocal::detect::DetectChessboard);
  check(orthocal::TheCharuco(), "opencv",
        "check: orthocal finds %zu of 35 ChArUco corners, OpenCV %zu\n",
        orthocal::detect::DetectCharuco);
  return orthocal::bench::RunWithRatios(
      argc, argv,
      {{"orthocal detect + refine + sample / libapriltag bare, 1280 x 960", "Detect/orthocal_full",
        "Detect/libapriltag_bare"},
       {"orthocal chessboard / findChessboardCorners + cornerSubPix, 1280 x 960",
        "Chessboard/orthocal", "Chessboard/opencv_find_subpix"},
       {"orthocal ChArUco / detectMarkers + interpolateCornersCharuco, 1280 x 960",
        "Charuco/orthocal", "Charuco/opencv_interpolate"}});
}
