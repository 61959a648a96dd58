// Undistortion speed at 1920 x 1080 (docs/performance.md):
//  * building camera-frame maps: orthocal's row-wise polynomial against OpenCV's
//    initUndistortRectifyMap for a 5-coefficient model, same size, same process;
//  * applying geometric + photometric correction to an 8-bit frame against cv::remap alone with
//    the same maps.
// The calibration is fitted to exact corner positions and intensities of a simulated camera
// (no rendering), with the degrees auto chooses.
#include <malloc.h>

#include <cstdio>

#include <benchmark/benchmark.h>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include "bench_ratios.h"
#include "orthocal/camera/camera_calibration.h"
#include "orthocal/correct/camera_undistort.h"
#include "orthocal/correct/undistort.h"
#include "orthocal/plane/calibration.h"
#include "orthocal/plane/plane_file.h"
#include "orthocal/sim/ground_truth.h"
#include "orthocal/sim/scene.h"
#include "orthocal/target/board_geometry.h"
#include "support/truth_detections.h"

namespace orthocal {
namespace {

const sim::Scene& TheScene() {
  static const sim::Scene s = sim::ParseScene(R"({
    "target": {"type": "aprilgrid", "rows": 8, "cols": 12, "tag_size": 0.04, "tag_spacing": 0.3},
    "camera": {"width": 1920, "height": 1080, "fx": 1150, "fy": 1150, "cx": 955, "cy": 541,
               "model": "brown_conrady", "k1": -0.3, "k2": 0.1, "p1": 0.0005, "p2": -0.0003},
    "pose": {"distance": 0.5, "rotation_deg": [6, -5, 2]},
    "levels": [0.25, 0.5, 1.0], "vignetting": {"v2": -0.35},
    "response": {"model": "gamma", "gamma": 2.2, "gain": 220, "dark": 6}})",
                                              "bench", ".");
  return s;
}

const model::PlaneModel& Model() {
  static const model::PlaneModel m = plane::ModelOf(plane::Calibrate(TruthDetections(TheScene())));
  return m;
}

void BM_OpenCvInitUndistortRectifyMap(benchmark::State& state) {
  const sim::Scene& s = TheScene();
  const cv::Matx33d k(s.camera.fx, 0, s.camera.cx, 0, s.camera.fy, s.camera.cy, 0, 0, 1);
  const cv::Vec<double, 5> dist(s.camera.k1, s.camera.k2, s.camera.p1, s.camera.p2, 0.0);
  for (auto _ : state) {
    // Fixed-point maps ready for remap, as orthocal builds them too; fresh buffers each time,
    // as orthocal's.
    cv::Mat mx, my;
    cv::initUndistortRectifyMap(k, dist, cv::noArray(), k,
                                cv::Size(s.camera.width, s.camera.height), CV_16SC2, mx, my);
    benchmark::DoNotOptimize(mx.data);
  }
}
BENCHMARK(BM_OpenCvInitUndistortRectifyMap)
    ->Name("Maps/opencv_initUndistortRectifyMap")
    ->Unit(benchmark::kMillisecond);

void BM_OrthocalCameraMaps(benchmark::State& state) {
  for (auto _ : state) {
    const correct::Undistorter u(Model(), {});
    benchmark::DoNotOptimize(u.map_x().data);
  }
}
BENCHMARK(BM_OrthocalCameraMaps)->Name("Maps/orthocal_camera")->Unit(benchmark::kMillisecond);

cv::Mat Frame8() {
  cv::Mat f(TheScene().camera.height, TheScene().camera.width, CV_8UC1);
  cv::randu(f, 60, 230);
  cv::GaussianBlur(f, f, cv::Size(5, 5), 1.5);
  return f;
}

void BM_OpenCvRemap(benchmark::State& state) {
  const correct::Undistorter u(Model(), {});
  const cv::Mat frame = Frame8();
  cv::Mat out;
  for (auto _ : state) {
    cv::remap(frame, out, u.fixed_xy(), u.fixed_frac(), cv::INTER_LINEAR, cv::BORDER_CONSTANT);
    benchmark::DoNotOptimize(out.data);
  }
}
BENCHMARK(BM_OpenCvRemap)->Name("Apply/opencv_remap")->Unit(benchmark::kMillisecond);

void BM_OrthocalGeometricPhotometric(benchmark::State& state) {
  correct::UndistortOptions o;
  o.photometric = true;
  const correct::Undistorter u(Model(), o);
  const cv::Mat frame = Frame8();
  for (auto _ : state) benchmark::DoNotOptimize(u.Apply(frame).data);
}
BENCHMARK(BM_OrthocalGeometricPhotometric)
    ->Name("Apply/orthocal_geometric_photometric")
    ->Unit(benchmark::kMillisecond);

// The same with the domain widened (--margin 1) so that nearly every output pixel is evaluated
// rather than filled: the worst case.
void BM_OrthocalGeometricPhotometricWholeFrame(benchmark::State& state) {
  correct::UndistortOptions o;
  o.photometric = true;
  o.margin = 1.0;
  const correct::Undistorter u(Model(), o);
  const cv::Mat frame = Frame8();
  for (auto _ : state) benchmark::DoNotOptimize(u.Apply(frame).data);
}
BENCHMARK(BM_OrthocalGeometricPhotometricWholeFrame)
    ->Name("Apply/orthocal_geometric_photometric_whole_frame")
    ->Unit(benchmark::kMillisecond);

// A camera model (many views) of the same lens over the whole frame: 20 views of a board, exact
// corners, the degrees auto chooses; undistorted to a pinhole image at alpha 0.
const sim::Scene& CameraScene() {
  static const sim::Scene s = sim::ParseScene(R"({"type": "camera",
    "target": {"type": "aprilgrid", "rows": 6, "cols": 6, "tag_size": 0.03, "tag_spacing": 0.3},
    "camera": {"width": 1920, "height": 1080, "fx": 1150, "fy": 1150, "cx": 955, "cy": 541,
               "model": "brown_conrady", "k1": -0.3, "k2": 0.1, "p1": 0.0005, "p2": -0.0003},
    "pose_generator": {"count": 20, "distance": [0.3, 0.6], "max_tilt_deg": 40, "in_view": 0.5, "seed": 5},
    "levels": [1.0]})",
                                              "bench", ".");
  return s;
}

const model::CameraModel& Camera() {
  static const model::CameraModel m = camera::CalibrateCamera(TruthDetections(CameraScene())).model;
  return m;
}

// The maps alone (as initUndistortRectifyMap makes them), and with the coverage flags too.
void BM_OrthocalCameraModelMaps(benchmark::State& state) {
  correct::CameraUndistortOptions o;
  o.coverage = state.range(0) != 0;
  for (auto _ : state) {
    const correct::CameraUndistorter u(Camera(), o);
    benchmark::DoNotOptimize(u.fixed_xy().data);
  }
}
BENCHMARK(BM_OrthocalCameraModelMaps)
    ->Name("Maps/orthocal_camera_model")
    ->Arg(0)
    ->Arg(1)
    ->Unit(benchmark::kMillisecond);

void BM_OpenCvRemapCameraModel(benchmark::State& state) {
  const correct::CameraUndistorter u(Camera(), {});
  const cv::Mat frame = Frame8();
  cv::Mat out;
  for (auto _ : state) {
    cv::remap(frame, out, u.fixed_xy(), u.fixed_frac(), cv::INTER_LINEAR, cv::BORDER_CONSTANT);
    benchmark::DoNotOptimize(out.data);
  }
}
BENCHMARK(BM_OpenCvRemapCameraModel)
    ->Name("Apply/opencv_remap_camera_model")
    ->Unit(benchmark::kMillisecond);

void BM_OrthocalCameraModelApply(benchmark::State& state) {
  const correct::CameraUndistorter u(Camera(), {});
  const cv::Mat frame = Frame8();
  for (auto _ : state) benchmark::DoNotOptimize(u.Apply(frame).data);
}
BENCHMARK(BM_OrthocalCameraModelApply)
    ->Name("Apply/orthocal_camera_model")
    ->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace orthocal

int main(int argc, char** argv) {
  // Large buffers from the heap, kept between iterations, for every method alike: on this
  // virtual machine a fresh page costs about 8 us to fault in, so a run that happens to get
  // fresh memory (glibc's choice, by the order of allocations) measures the page faults.
  mallopt(M_MMAP_THRESHOLD, 256 << 20);
  mallopt(M_TRIM_THRESHOLD, 512 << 20);
  const orthocal::model::PlaneModel& m = orthocal::Model();
  const orthocal::correct::Undistorter u(m, {});
  orthocal::correct::UndistortOptions wide;
  wide.margin = 1.0;
  const orthocal::correct::Undistorter w(m, wide);
  std::printf("the calibrated board covers %.0f %% of the frame (%.0f %% with --margin 1)\n",
              100.0 - 100.0 * u.outside_domain() / u.output_size().area(),
              100.0 - 100.0 * w.outside_domain() / w.output_size().area());
  std::printf(
      "calibration: forward degrees pixel_x %d,%d; level inverse %d,%d,%d\n",
      m.forward[0].map.exponents().max_degrees()[0], m.forward[0].map.exponents().max_degrees()[1],
      m.inverse[2].map.exponents().max_degrees()[0], m.inverse[2].map.exponents().max_degrees()[1],
      m.inverse[2].map.exponents().max_degrees()[2]);
  const orthocal::model::CameraModel& cm = orthocal::Camera();
  std::printf("camera model: %zu views, %s core, degree %d + radial to %d, coverage %.1f %%\n",
              cm.views.size(), orthocal::model::CoreName(cm.core).c_str(), cm.lens_degree,
              cm.lens_radial_degree, 100 * cm.summary.coverage);
  return orthocal::bench::RunWithRatios(
      argc, argv,
      {{"orthocal camera-model maps (whole frame, alpha 0) / OpenCV initUndistortRectifyMap, 1920 "
        "x 1080",
        "Maps/orthocal_camera_model/0", "Maps/opencv_initUndistortRectifyMap"},
       {"the same with the coverage flags / OpenCV initUndistortRectifyMap",
        "Maps/orthocal_camera_model/1", "Maps/opencv_initUndistortRectifyMap"},
       {"orthocal camera-model undistortion / cv::remap alone with the same maps, 1920 x 1080 "
        "8-bit",
        "Apply/orthocal_camera_model", "Apply/opencv_remap_camera_model"},
       {"orthocal camera maps / OpenCV initUndistortRectifyMap, 1920 x 1080",
        "Maps/orthocal_camera", "Maps/opencv_initUndistortRectifyMap"},
       {"orthocal geometric + photometric / cv::remap alone, 1920 x 1080 8-bit",
        "Apply/orthocal_geometric_photometric", "Apply/opencv_remap"},
       {"the same, domain widened to the whole frame / cv::remap alone",
        "Apply/orthocal_geometric_photometric_whole_frame", "Apply/opencv_remap"}});
}
