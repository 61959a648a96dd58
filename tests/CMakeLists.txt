find_package(GTest REQUIRED)
include(GoogleTest)

# orthocal_add_test(<module> <concept> LIBS ...): tests/<module>/<concept>_test.cc
function(orthocal_add_test module concept)
  cmake_parse_arguments(ARG "" "" "LIBS" ${ARGN})
  set(target ${module}_${concept}_test)
  add_executable(${target} ${module}/${concept}_test.cc)
  target_link_libraries(${target} PRIVATE ${ARG_LIBS} GTest::gtest GTest::gtest_main orthocal_warnings)
  target_include_directories(${target} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_definitions(${target} PRIVATE
    ORTHOCAL_BINARY="$<TARGET_FILE:orthocal>"
    ORTHOCAL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  gtest_discover_tests(${target} DISCOVERY_MODE PRE_TEST TEST_PREFIX "${module}." )
endfunction()

orthocal_add_test(core exponent_set LIBS orthocal::core)
orthocal_add_test(core axis_scaling LIBS orthocal::core)
orthocal_add_test(core orthonormal_polynomials_1d LIBS orthocal::core)
orthocal_add_test(core orthonormal_basis LIBS orthocal::core)
orthocal_add_test(core recursive_estimator LIBS orthocal::core orthocal::sim)
orthocal_add_test(core polynomial_fit LIBS orthocal::core orthocal::sim)
orthocal_add_test(core scattered_fit LIBS orthocal::core)
orthocal_add_test(core robust_statistics LIBS orthocal::core)
orthocal_add_test(core model_selection LIBS orthocal::core)
orthocal_add_test(core text_file LIBS orthocal::core)
orthocal_add_test(crosscheck ceres_polynomial_fit LIBS orthocal::crosscheck orthocal::sim)
orthocal_add_test(sim gaussian_noise LIBS orthocal::sim)
orthocal_add_test(paper paper_example LIBS orthocal::paper)
orthocal_add_test(cli paper_command LIBS nlohmann_json::nlohmann_json)
add_dependencies(cli_paper_command_test orthocal)

# The exported package: install into a scratch prefix and build a consumer with find_package.
add_test(NAME install.find_package
  COMMAND ${CMAKE_COMMAND}
    -DBUILD_DIR=${PROJECT_BINARY_DIR}
    -DSOURCE_DIR=${CMAKE_CURRENT_SOURCE_DIR}/install/consumer
    -DWORK_DIR=${PROJECT_BINARY_DIR}/install_test
    -DGENERATOR=${CMAKE_GENERATOR}
    "-DCONSUMER_FLAGS=$<$<BOOL:${ORTHOCAL_SANITIZE}>:-fsanitize=address,undefined -DEIGEN_MALLOC_ALREADY_ALIGNED=1>"
    -P ${CMAKE_CURRENT_SOURCE_DIR}/install/run_install_test.cmake)
set_tests_properties(install.find_package PROPERTIES LABELS install TIMEOUT 600)

orthocal_add_test(io atomic_file LIBS orthocal::io)
orthocal_add_test(json json_input LIBS orthocal::json)
orthocal_add_test(target target_spec LIBS orthocal::target)
orthocal_add_test(target board_geometry LIBS orthocal::target)
orthocal_add_test(target target_render LIBS orthocal::target opencv_imgcodecs ${APRILTAG_LIBRARY})
target_include_directories(target_target_render_test SYSTEM PRIVATE ${APRILTAG_INCLUDE_DIR})
orthocal_add_test(sim camera_model LIBS orthocal::sim)
orthocal_add_test(sim pose_generator LIBS orthocal::sim)
orthocal_add_test(sim simulate LIBS orthocal::sim opencv_imgproc opencv_imgcodecs nlohmann_json::nlohmann_json)
orthocal_add_test(cli target_command LIBS orthocal::io)
add_dependencies(cli_target_command_test orthocal)
orthocal_add_test(detect board_detector LIBS orthocal::detect orthocal::sim opencv_imgcodecs opencv_imgproc)
orthocal_add_test(detect detector_sweep LIBS orthocal::detect orthocal::sim)
orthocal_add_test(detect chessboard_detector LIBS orthocal::detect orthocal::sim opencv_imgcodecs)
orthocal_add_test(detect charuco_detector LIBS orthocal::detect orthocal::sim opencv_aruco)
orthocal_add_test(detect detector_stages LIBS orthocal::detect orthocal::sim)
# The stages are internal: their headers are in src/detect.
target_include_directories(detect_detector_stages_test PRIVATE ${PROJECT_SOURCE_DIR}/src/detect)
orthocal_add_test(detect capture_manifest LIBS orthocal::detect)
orthocal_add_test(detect corner_files LIBS orthocal::detect)
orthocal_add_test(detect manifest_detection LIBS orthocal::detect orthocal::plane nlohmann_json::nlohmann_json)
orthocal_add_test(cli detect_command LIBS orthocal::io nlohmann_json::nlohmann_json)
add_dependencies(cli_detect_command_test orthocal)
orthocal_add_test(plane calibration LIBS orthocal::plane orthocal::sim)
orthocal_add_test(verdict quality_verdict LIBS orthocal::verdict orthocal::camera orthocal::sim)
orthocal_add_test(plane degraded_input LIBS orthocal::plane orthocal::sim opencv_imgcodecs opencv_imgproc nlohmann_json::nlohmann_json)
orthocal_add_test(correct undistort LIBS orthocal::correct orthocal::plane orthocal::sim opencv_imgcodecs)
orthocal_add_test(correct camera_undistort LIBS orthocal::correct orthocal::camera orthocal::sim opencv_calib3d)
orthocal_add_test(correct stereo_rectify LIBS orthocal::correct orthocal::camera orthocal::sim)
orthocal_add_test(cli calibrate_command LIBS orthocal::io nlohmann_json::nlohmann_json opencv_imgcodecs)
add_dependencies(cli_calibrate_command_test orthocal)

orthocal_add_test(classical opencv_camera LIBS orthocal::classical orthocal::sim)
orthocal_add_test(model camera_model LIBS orthocal::model)
orthocal_add_test(camera camera_calibration LIBS orthocal::camera orthocal::classical orthocal::sim)
orthocal_add_test(camera camera_stages LIBS orthocal::camera orthocal::sim)
orthocal_add_test(camera rig_calibration LIBS orthocal::camera orthocal::sim)
# The stages are internal: their headers are in src/camera.
target_include_directories(camera_camera_stages_test PRIVATE ${PROJECT_SOURCE_DIR}/src/camera
  ${PROJECT_SOURCE_DIR}/src)
orthocal_add_test(camera every_lens LIBS orthocal::camera orthocal::sim)
target_include_directories(camera_every_lens_test PRIVATE ${PROJECT_SOURCE_DIR}/src/camera
  ${PROJECT_SOURCE_DIR}/src)
orthocal_add_test(camera real_camera LIBS orthocal::camera)
orthocal_add_test(camera projection_uncertainty LIBS orthocal::camera orthocal::sim)
orthocal_add_test(camera frame_photometry LIBS orthocal::camera orthocal::sim orthocal::report opencv_imgcodecs)
orthocal_add_test(compare comparison LIBS orthocal::compare orthocal::sim)
orthocal_add_test(compare view_pose LIBS orthocal::compare)
orthocal_add_test(cli compare_command LIBS orthocal::io nlohmann_json::nlohmann_json)
orthocal_add_test(cli export_command LIBS orthocal::interop orthocal::sim orthocal::io opencv_calib3d opencv_imgcodecs opencv_imgproc)
add_dependencies(cli_export_command_test orthocal)
orthocal_add_test(cli rig_command LIBS orthocal::camera orthocal::sim orthocal::io opencv_imgcodecs nlohmann_json::nlohmann_json)
add_dependencies(cli_rig_command_test orthocal)
orthocal_add_test(report report_pages)
add_dependencies(report_report_pages_test orthocal)
orthocal_add_test(cli init_command LIBS orthocal::detect orthocal::io opencv_imgcodecs opencv_imgproc)
add_dependencies(cli_init_command_test orthocal)
orthocal_add_test(cli camera_command LIBS nlohmann_json::nlohmann_json)
add_dependencies(cli_camera_command_test orthocal)

# Not a test: the accuracy figures of docs/calibration.md (build/tests/measure_camera_truth CALIB SCENE).
add_executable(measure_camera_truth support/measure_camera_truth.cc)
target_link_libraries(measure_camera_truth PRIVATE orthocal::model orthocal::sim orthocal_warnings)
target_include_directories(measure_camera_truth PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})

# Hostile input across every subcommand and format: exit codes, one-line errors, no output touched.
orthocal_add_test(hostile hostile_input LIBS nlohmann_json::nlohmann_json opencv_imgcodecs opencv_core)
add_dependencies(hostile_hostile_input_test orthocal)
