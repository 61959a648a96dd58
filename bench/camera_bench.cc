// A whole camera calibration from 30 views (docs/performance.md): orthocal's CalibrateCamera
// (the OpenCV start, the alternation, the core and degree search, outliers, the inverse and the
// summary) against OpenCV's calibrateCamera with the rational model on the same corners, with its
// default solver and with CALIB_USE_LU, in the same process. The corners are the simulator's
// truth for testdata/scenes/wide_brown_30.json with 0.03 px noise (no rendering, no detection).
#include <malloc.h>

#include <cfloat>
#include <cstdio>

#include <benchmark/benchmark.h>
#include <opencv2/calib3d.hpp>

#include "bench_ratios.h"
#include "orthocal/camera/camera_calibration.h"
#include "orthocal/sim/scene.h"
#include "support/truth_detections.h"

namespace orthocal {
namespace {

const detect::ManifestDetection& Corners() {
  static const detect::ManifestDetection d = TruthDetections(
      sim::LoadScene(std::string(ORTHOCAL_SOURCE_DIR) + "/testdata/scenes/wide_brown_30.json"),
      0.03, 7);
  return d;
}

struct OpenCvInput {
  std::vector<std::vector<cv::Point3f>> object;
  std::vector<std::vector<cv::Point2f>> image;
  cv::Size size;
};

const OpenCvInput& Input() {
  static const OpenCvInput in = [] {
    OpenCvInput o;
    for (const detect::CaptureDetection& c : Corners().captures) {
      std::vector<cv::Point3f> b;
      std::vector<cv::Point2f> p;
      for (const detect::DetectedCorner& k : c.detection.corners) {
        b.emplace_back(static_cast<float>(k.board_x), static_cast<float>(k.board_y), 0.f);
        p.emplace_back(static_cast<float>(k.pixel_x), static_cast<float>(k.pixel_y));
      }
      o.object.push_back(b);
      o.image.push_back(p);
      o.size = cv::Size(c.width, c.height);
    }
    return o;
  }();
  return in;
}

double OpenCvRational(int extra_flags) {
  const OpenCvInput& in = Input();
  cv::Mat k, d;
  std::vector<cv::Mat> r, t;
  return cv::calibrateCamera(in.object, in.image, in.size, k, d, r, t,
                             cv::CALIB_RATIONAL_MODEL | extra_flags);
}

void BM_Orthocal(benchmark::State& state) {
  for (auto _ : state) benchmark::DoNotOptimize(camera::CalibrateCamera(Corners()));
}
BENCHMARK(BM_Orthocal)->Name("Camera/orthocal")->Unit(benchmark::kMillisecond);

void BM_OpenCvRational(benchmark::State& state) {
  for (auto _ : state) benchmark::DoNotOptimize(OpenCvRational(0));
}
BENCHMARK(BM_OpenCvRational)->Name("Camera/opencv_rational")->Unit(benchmark::kMillisecond);

void BM_OpenCvRationalLu(benchmark::State& state) {
  for (auto _ : state) benchmark::DoNotOptimize(OpenCvRational(cv::CALIB_USE_LU));
}
BENCHMARK(BM_OpenCvRationalLu)->Name("Camera/opencv_rational_lu")->Unit(benchmark::kMillisecond);

// Both must have calibrated the camera before their times mean anything.
void CheckAgreement() {
  const camera::CameraCalibration c = camera::CalibrateCamera(Corners());
  const double rms = OpenCvRational(0);
  std::printf(
      "check: orthocal RMS %.4f px (%s core, degree %d+r%d), OpenCV rational RMS %.4f px, %zu "
      "views\n",
      c.model.summary.rms, model::CoreName(c.model.core).c_str(), c.degree, c.radial, rms,
      Corners().captures.size());
  if (!(c.model.summary.rms < 0.06) || !(rms < 0.06)) {
    std::fprintf(stderr, "camera_bench: a calibration failed\n");
    std::exit(1);
  }
}

}  // namespace
}  // namespace orthocal

int main(int argc, char** argv) {
  mallopt(M_MMAP_THRESHOLD, 256 << 20);  // as the orthocal binary does
  mallopt(M_TRIM_THRESHOLD, 512 << 20);
  orthocal::CheckAgreement();
  return orthocal::bench::RunWithRatios(argc, argv,
                                        {{"orthocal / OpenCV rational calibrateCamera, 30 views",
                                          "Camera/orthocal", "Camera/opencv_rational"},
                                         {"orthocal / OpenCV rational with CALIB_USE_LU",
                                          "Camera/orthocal", "Camera/opencv_rational_lu"}});
}
