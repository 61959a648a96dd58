# Google Benchmark programs. Run them from the build tree, e.g. build/bench/fit_bench; each prints
# the usual table and then the ratios against its same-process baselines (docs/performance.md).
add_library(orthocal_bench_support STATIC bench_ratios.cc)
target_link_libraries(orthocal_bench_support PUBLIC benchmark::benchmark orthocal_warnings)
target_include_directories(orthocal_bench_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/tests)

add_executable(fit_bench fit_bench.cc)
target_link_libraries(fit_bench PRIVATE orthocal::core orthocal::crosscheck orthocal_bench_support
  orthocal_warnings)

add_executable(detect_bench detect_bench.cc)
target_link_libraries(detect_bench PRIVATE orthocal::detect orthocal::sim orthocal_bench_support orthocal_warnings
  opencv_calib3d opencv_imgproc opencv_aruco)

add_executable(undistort_bench undistort_bench.cc)
target_link_libraries(undistort_bench PRIVATE orthocal::correct orthocal::camera orthocal::plane orthocal::sim opencv_calib3d opencv_imgproc
  orthocal_bench_support orthocal_warnings)

add_executable(camera_bench camera_bench.cc)
target_link_libraries(camera_bench PRIVATE orthocal::camera orthocal::sim opencv_calib3d orthocal_bench_support orthocal_warnings)
target_compile_definitions(camera_bench PRIVATE ORTHOCAL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
