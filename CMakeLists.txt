cmake_minimum_required(VERSION 3.22)
project(orthocal VERSION 0.1.0 LANGUAGES CXX)

# orthocal: calibrate a camera as a coordinate-and-brightness measuring device with
# polynomials orthonormal on the calibration lattice (V. P. Sizov's method).

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(ORTHOCAL_WERROR "Treat compiler warnings as errors (CI does)" OFF)
option(ORTHOCAL_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(ORTHOCAL_BUILD_TESTS "Build the GoogleTest suite" ON)
option(ORTHOCAL_BUILD_BENCH "Build the Google Benchmark programs" ON)
option(ORTHOCAL_PYTHON "Build the Python module build/python/orthocal*.so (Debian's pybind11-dev, python3-dev)" ON)
option(ORTHOCAL_FUZZ "Build the libFuzzer targets in fuzz/ (clang only; tools/fuzz does this)" OFF)

include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(Ceres 2.1 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs calib3d photo aruco)
find_path(APRILTAG_INCLUDE_DIR apriltag/apriltag.h REQUIRED)
find_library(APRILTAG_LIBRARY apriltag REQUIRED)
find_library(APRILTAG_UTILS_LIBRARY apriltag-utils REQUIRED)  # image_u8 helpers live here

# Warnings for our own code only; third-party headers come in as SYSTEM through their targets.
add_library(orthocal_warnings INTERFACE)
target_compile_options(orthocal_warnings INTERFACE -Wall -Wextra -Wpedantic)
if(ORTHOCAL_WERROR)
  target_compile_options(orthocal_warnings INTERFACE -Werror)
endif()
if(ORTHOCAL_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "ORTHOCAL_FUZZ needs clang (CXX=clang++); tools/fuzz configures it")
  endif()
  # Coverage instrumentation for everything the targets link; -fsanitize=fuzzer (libFuzzer's
  # main) only on the targets themselves (fuzz/CMakeLists.txt).
  add_compile_options(-fsanitize=fuzzer-no-link)
  set(ORTHOCAL_SANITIZE ON)
endif()
if(ORTHOCAL_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=all)
  add_link_options(-fsanitize=address,undefined)
  # Under ASan, Eigen switches to its own aligned allocator, but Debian's libceres.a (built
  # without ASan) carries an out-of-line copy of Eigen's aligned_malloc using plain malloc, and
  # the linker keeps one copy for everybody: memory from one scheme was freed by the other.
  # ASan's malloc is 16-byte aligned, which is all Eigen needs, so every translation unit is told
  # so and all use the plain scheme.
  add_compile_definitions(EIGEN_MALLOC_ALREADY_ALIGNED=1)
endif()

# The headers nearly every translation unit parses, Eigen's above all (about 1.9 s of a
# translation unit's compile): precompiled once here and reused by every module (REUSE_FROM; the
# compile flags are the same everywhere). A build mechanism only: the sources still include what
# they use.
add_library(orthocal_pch OBJECT src/core/precompiled.cc)
set_target_properties(orthocal_pch PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_link_libraries(orthocal_pch PRIVATE Eigen3::Eigen opencv_core orthocal_warnings)
target_precompile_headers(orthocal_pch PRIVATE <Eigen/Dense> <opencv2/core.hpp> <functional>
  <map> <optional> <string> <vector>)

# orthocal_add_module(NAME SOURCES ... [PUBLIC ...] [PRIVATE ...])
# One library per module: orthocal_<name>, aliased orthocal::<name>, headers in include/orthocal/<name>/.
function(orthocal_add_module name)
  cmake_parse_arguments(ARG "" "" "SOURCES;PUBLIC;PRIVATE" ${ARGN})
  add_library(orthocal_${name} ${ARG_SOURCES})
  add_library(orthocal::${name} ALIAS orthocal_${name})
  set_target_properties(orthocal_${name} PROPERTIES EXPORT_NAME ${name} POSITION_INDEPENDENT_CODE ON)
  target_include_directories(orthocal_${name} PUBLIC
    $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  # Private headers shared between modules (crosscheck/solver_options.h) as "module/header.h".
  target_include_directories(orthocal_${name} PRIVATE ${PROJECT_SOURCE_DIR}/src)
  target_link_libraries(orthocal_${name} PUBLIC ${ARG_PUBLIC} PRIVATE ${ARG_PRIVATE}
    $<BUILD_INTERFACE:orthocal_warnings>)
  target_precompile_headers(orthocal_${name} REUSE_FROM orthocal_pch)
  # Where the precompiled header cannot be used (a warning, an error with -Werror), its headers
  # are parsed: every module can find them.
  target_include_directories(orthocal_${name} SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
  install(TARGETS orthocal_${name} EXPORT orthocalTargets
    ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
    LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
  install(DIRECTORY include/orthocal/${name} DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/orthocal)
endfunction()

orthocal_add_module(core
  SOURCES
    src/core/axis_scaling.cc
    src/core/monomials.cc
    src/core/exponent_set.cc
    src/core/orthonormal_polynomials_1d.cc
    src/core/orthonormal_basis.cc
    src/core/polynomial_map.cc
    src/core/recursive_estimator.cc
    src/core/lattice.cc
    src/core/polynomial_fit.cc
    src/core/text_file.cc
    src/core/scattered_fit.cc
    src/core/robust_statistics.cc
  PUBLIC Eigen3::Eigen)

# JSON input read strictly (orthocal::json::Parse, json::Object): every JSON file orthocal reads.
orthocal_add_module(json
  SOURCES src/json/json_input.cc
  PUBLIC orthocal::core nlohmann_json::nlohmann_json)

# The calibration models and calib.json: what evaluating a calibration needs, and nothing of the
# detector, Ceres or OpenCV.
orthocal_add_module(model
  SOURCES src/model/plane_model.cc src/model/camera_model.cc src/model/calibration_file.cc
    src/model/calibration_file_write.cc
    src/model/classical_model.cc
  PUBLIC orthocal::core
  PRIVATE orthocal::json)

orthocal_add_module(crosscheck
  SOURCES src/crosscheck/ceres_polynomial_fit.cc
  PUBLIC orthocal::core
  PRIVATE Ceres::ceres)

# OpenCV's image codecs live in a plugin that io opens on the first decode or encode
# (src/io/image_codecs.h): linked, libopencv_imgcodecs and its ~120 libraries cost every run of
# every program a tenth of a second to load. It is looked for in the build tree, then installed.
add_library(orthocal_image_codecs MODULE src/io/image_codecs_plugin.cc)
set_target_properties(orthocal_image_codecs PROPERTIES PREFIX ""
  LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/lib CXX_VISIBILITY_PRESET hidden)
target_include_directories(orthocal_image_codecs PRIVATE ${PROJECT_SOURCE_DIR}/src)
target_link_libraries(orthocal_image_codecs PRIVATE opencv_imgcodecs opencv_core orthocal_warnings)
install(TARGETS orthocal_image_codecs LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}/orthocal)

orthocal_add_module(io
  SOURCES src/io/atomic_file.cc src/io/image_io.cc src/io/image_codecs.cc src/io/image_header.cc
    src/io/csv.cc src/io/exif.cc
  PUBLIC orthocal::core orthocal::json opencv_core
  PRIVATE opencv_imgproc ${CMAKE_DL_LIBS})
target_compile_definitions(orthocal_io PRIVATE
  ORTHOCAL_IMAGE_CODECS_BUILD="$<TARGET_FILE:orthocal_image_codecs>"
  ORTHOCAL_IMAGE_CODECS_INSTALL="${CMAKE_INSTALL_FULL_LIBDIR}/orthocal/orthocal_image_codecs.so")
add_dependencies(orthocal_io orthocal_image_codecs)

orthocal_add_module(target
  SOURCES
    src/target/target_spec.cc
    src/target/tag_family.cc
    src/target/board_geometry.cc
    src/target/charuco_geometry.cc
    src/target/aruco_dictionary.cc
    src/target/target_render.cc
  PUBLIC orthocal::core orthocal::io opencv_core
  PRIVATE nlohmann_json::nlohmann_json opencv_aruco ${APRILTAG_LIBRARY} ${APRILTAG_UTILS_LIBRARY})
target_include_directories(orthocal_target SYSTEM PRIVATE ${APRILTAG_INCLUDE_DIR})

orthocal_add_module(sim
  SOURCES
    src/sim/gaussian_noise.cc
    src/sim/paper_sensor.cc
    src/sim/camera_model.cc
    src/sim/scene.cc
    src/sim/pose_generator.cc
    src/sim/ground_truth.cc
    src/sim/simulate.cc
  PUBLIC orthocal::core orthocal::target orthocal::io opencv_core
  PRIVATE opencv_imgproc nlohmann_json::nlohmann_json)

orthocal_add_module(detect
  SOURCES src/detect/capture_manifest.cc src/detect/board_detector.cc src/detect/manifest_detection.cc
    src/detect/board_frame.cc src/detect/apriltag_runner.cc src/detect/tag_search.cc
    src/detect/neighbour_check.cc src/detect/tag_recovery.cc src/detect/corner_refinement.cc
    src/detect/corner_files.cc src/detect/manifest_init.cc
    src/detect/chessboard_detector.cc src/detect/chessboard_growth.cc src/detect/saddle_refinement.cc
    src/detect/saddle_check.cc
    src/detect/charuco_detector.cc src/detect/corner_observations.cc
  PUBLIC orthocal::target orthocal::io opencv_core
  PRIVATE opencv_imgproc opencv_calib3d opencv_aruco nlohmann_json::nlohmann_json ${APRILTAG_LIBRARY} ${APRILTAG_UTILS_LIBRARY})
target_include_directories(orthocal_detect SYSTEM PRIVATE ${APRILTAG_INCLUDE_DIR})

# The plane calibration: one fixed pose, the forward and inverse maps over the board and levels.
orthocal_add_module(plane
  SOURCES src/plane/capture_screening.cc src/plane/lattice_assembly.cc src/plane/plane_component.cc
    src/plane/calibration.cc src/plane/plane_file.cc
  PUBLIC orthocal::core orthocal::detect orthocal::model
  PRIVATE nlohmann_json::nlohmann_json)

# The quality verdicts of a plane and a camera calibration.
orthocal_add_module(verdict
  SOURCES src/verdict/quality_verdict.cc
  PUBLIC orthocal::plane orthocal::model)

# OpenCV's classical models (calibrateCamera with 5, 8 or 12 coefficients, cv::fisheye) and
# response curves (Debevec, Robertson): the camera start uses the first, compare both.
orthocal_add_module(classical
  SOURCES src/classical/opencv_camera.cc src/classical/response_curve.cc
  PUBLIC orthocal::model opencv_core
  PRIVATE orthocal::core opencv_calib3d opencv_photo)

# Camera calibration from many views: the camera model estimated with the orthonormal estimator,
# the poses by Ceres, from orthocal's own radial start (or OpenCV's).
orthocal_add_module(camera
  SOURCES
    src/camera/camera_calibration.cc
    src/camera/lens_problem.cc
    src/camera/lens_residuals.cc
    src/camera/camera_start.cc
    src/camera/opencv_initialisation.cc
    src/camera/radial_start.cc
    src/camera/alternation.cc
    src/camera/shape_search.cc
    src/camera/lens_outliers.cc
    src/camera/lens_inverse.cc
    src/camera/lens_uncertainty.cc
    src/camera/joint_crosscheck.cc
    src/camera/frame_photometry.cc
    src/camera/photometry_physics.cc
    src/camera/photometry_samples.cc
    src/camera/camera_summary.cc
    src/camera/rig_calibration.cc
  PUBLIC orthocal::model orthocal::detect
  PRIVATE orthocal::classical Ceres::ceres opencv_calib3d)

# The camera calibration's stages are one problem over the same Eigen types: compiled as one
# unit, Eigen's templates are instantiated once instead of in each stage's file (a unity build
# of these files only; their anonymous namespaces share no name).
set_target_properties(orthocal_camera PROPERTIES UNITY_BUILD ON UNITY_BUILD_MODE GROUP)
set_source_files_properties(
  src/camera/camera_calibration.cc src/camera/lens_problem.cc src/camera/camera_start.cc
  src/camera/alternation.cc src/camera/shape_search.cc src/camera/lens_outliers.cc
  src/camera/lens_inverse.cc src/camera/lens_uncertainty.cc src/camera/joint_crosscheck.cc
  TARGET_DIRECTORY orthocal_camera PROPERTIES UNITY_GROUP stages)

orthocal_add_module(correct
  SOURCES src/correct/undistort.cc src/correct/camera_undistort.cc src/correct/smooth_maps.cc
    src/correct/stereo_rectify.cc
  PUBLIC orthocal::model opencv_core
  PRIVATE opencv_imgproc)

# compare's mrcal baseline is a Python script run with Debian's python3 where it has mrcal; the
# binary carries its text (src/compare/mrcal_baseline.py).
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/src/compare/mrcal_baseline.py)
file(READ ${PROJECT_SOURCE_DIR}/src/compare/mrcal_baseline.py ORTHOCAL_MRCAL_SCRIPT)
file(WRITE ${PROJECT_BINARY_DIR}/generated/mrcal_baseline_script.h
  "#pragma once\n// Generated from src/compare/mrcal_baseline.py by CMake.\nconstexpr const char* kMrcalBaselineScript = R\"PY(${ORTHOCAL_MRCAL_SCRIPT})PY\";\n")

# orthocal compare: orthocal against Ceres and the classical solvers on held-out tags, views and
# levels.
orthocal_add_module(compare
  SOURCES src/compare/comparison.cc src/compare/comparison_text.cc
    src/compare/photometry_comparison.cc src/compare/view_pose.cc src/compare/view_comparison.cc
    src/compare/rig_comparison.cc
  PUBLIC orthocal::plane orthocal::camera orthocal::classical opencv_core
  PRIVATE orthocal::crosscheck orthocal::io opencv_imgproc opencv_calib3d nlohmann_json::nlohmann_json)

target_include_directories(orthocal_compare PRIVATE ${PROJECT_BINARY_DIR}/generated)

orthocal_add_module(report
  SOURCES src/report/calibration_report.cc src/report/comparison_report.cc src/report/camera_report.cc
    src/report/camera_figures.cc
    src/report/rig_report.cc
    src/report/provenance.cc src/report/thumbnail.cc src/report/drawing.cc
  PUBLIC orthocal::plane orthocal::compare orthocal::camera orthocal::verdict orthocal::correct
  PRIVATE opencv_imgproc orthocal::io)
target_compile_definitions(orthocal_report PRIVATE ORTHOCAL_VERSION="${PROJECT_VERSION}")

# Exports into other tools' formats: classical models fitted to orthocal's projection, remap maps.
orthocal_add_module(interop
  SOURCES src/interop/camera_export.cc src/interop/remap_maps.cc src/interop/rig_export.cc
  PUBLIC orthocal::model opencv_core
  PRIVATE orthocal::correct Ceres::ceres opencv_calib3d)

orthocal_add_module(paper
  SOURCES src/paper/paper_example.cc
  PUBLIC orthocal::core orthocal::sim
  PRIVATE orthocal::crosscheck)

# The command-line tool: build/orthocal.
add_executable(orthocal
  tools/orthocal/main.cc
  tools/orthocal/cli_support.cc
  tools/orthocal/paper_command.cc
  tools/orthocal/target_command.cc
  tools/orthocal/simulate_command.cc
  tools/orthocal/detect_command.cc
  tools/orthocal/calibrate_command.cc
  tools/orthocal/rig_calibrate.cc
  tools/orthocal/undistort_command.cc
  tools/orthocal/map_command.cc
  tools/orthocal/compare_command.cc
  tools/orthocal/export_command.cc
  tools/orthocal/init_command.cc)
target_link_libraries(orthocal PRIVATE orthocal::compare orthocal::paper orthocal::target orthocal::plane orthocal::camera orthocal::verdict orthocal::report orthocal::correct orthocal::interop opencv_imgproc CLI11::CLI11 nlohmann_json::nlohmann_json
  orthocal_warnings)
set_target_properties(orthocal PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
# Every command parses CLI11 and nlohmann-json: once, as a precompiled header. The commands are
# compiled as two units (a unity build in two groups, one for each core): each command's own code
# is small beside the headers it parses and the templates it instantiates. Their anonymous
# namespaces share no name.
target_precompile_headers(orthocal PRIVATE <CLI/CLI.hpp> <nlohmann/json.hpp>)
set_target_properties(orthocal PROPERTIES UNITY_BUILD ON UNITY_BUILD_MODE GROUP)
set_source_files_properties(
  tools/orthocal/main.cc tools/orthocal/calibrate_command.cc tools/orthocal/paper_command.cc
  tools/orthocal/target_command.cc tools/orthocal/init_command.cc
  tools/orthocal/simulate_command.cc
  TARGET_DIRECTORY orthocal PROPERTIES UNITY_GROUP commands_a)
set_source_files_properties(
  tools/orthocal/cli_support.cc tools/orthocal/undistort_command.cc
  tools/orthocal/detect_command.cc tools/orthocal/map_command.cc
  tools/orthocal/export_command.cc tools/orthocal/compare_command.cc
  tools/orthocal/rig_calibrate.cc
  TARGET_DIRECTORY orthocal PROPERTIES UNITY_GROUP commands_b)
# What tools/demo runs, and so all it builds: the CLI, and the Python module (below).
add_custom_target(demo)
add_dependencies(demo orthocal)
install(TARGETS orthocal RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

# Package config, so that other projects can find_package(orthocal) and link orthocal::<module>.
install(TARGETS orthocal_warnings EXPORT orthocalTargets)
install(EXPORT orthocalTargets NAMESPACE orthocal:: FILE orthocalTargets.cmake
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/orthocal)
configure_package_config_file(cmake/orthocalConfig.cmake.in
  ${PROJECT_BINARY_DIR}/orthocalConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/orthocal)
write_basic_package_version_file(${PROJECT_BINARY_DIR}/orthocalConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/orthocalConfig.cmake ${PROJECT_BINARY_DIR}/orthocalConfigVersion.cmake
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/orthocal)

# The Python module, for Debian's python3 (not another python3 that may come first on PATH: its
# numpy and ABI are not the ones built against).
if(ORTHOCAL_PYTHON)
  if(NOT DEFINED Python_EXECUTABLE AND EXISTS /usr/bin/python3)
    set(Python_EXECUTABLE /usr/bin/python3)
  endif()
  set(PYBIND11_FINDPYTHON ON)
  find_package(pybind11 2.10 CONFIG QUIET)
  if(pybind11_FOUND)
    # NO_EXTRAS: no link-time optimisation (a minute of serial LTO for nothing measurable here).
    pybind11_add_module(orthocal_python MODULE NO_EXTRAS python/orthocal_module.cc)
    set_target_properties(orthocal_python PROPERTIES OUTPUT_NAME orthocal
      LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/python)
    target_link_libraries(orthocal_python PRIVATE orthocal::model orthocal::correct orthocal::interop
      orthocal_warnings)
    add_dependencies(demo orthocal_python)
  else()
    message(STATUS "orthocal: pybind11 not found (apt install pybind11-dev python3-dev); no Python module")
    set(ORTHOCAL_PYTHON OFF)
  endif()
endif()

if(ORTHOCAL_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(ORTHOCAL_BUILD_BENCH)
  find_package(benchmark REQUIRED)
  add_subdirectory(bench)
endif()
if(ORTHOCAL_FUZZ)
  add_subdirectory(fuzz)
endif()
