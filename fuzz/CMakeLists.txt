# libFuzzer targets, one per input format (fuzz/README.md). Built by tools/fuzz into build-fuzz/
# with clang, -fsanitize=fuzzer,address,undefined; `ninja orthocal_fuzzers` builds only them and
# the modules they read with.
set(ORTHOCAL_FUZZERS)
function(orthocal_add_fuzzer name)
  add_executable(${name} ${name}.cc)
  target_link_libraries(${name} PRIVATE ${ARGN} orthocal_warnings)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/fuzz)
  set(ORTHOCAL_FUZZERS ${ORTHOCAL_FUZZERS} ${name} PARENT_SCOPE)
endfunction()

orthocal_add_fuzzer(fuzz_manifest orthocal::detect)
orthocal_add_fuzzer(fuzz_target_spec orthocal::target)
orthocal_add_fuzzer(fuzz_scene orthocal::sim)
orthocal_add_fuzzer(fuzz_calibration orthocal::model)
orthocal_add_fuzzer(fuzz_csv orthocal::io)
orthocal_add_fuzzer(fuzz_corner_files orthocal::detect)
orthocal_add_fuzzer(fuzz_image orthocal::io)
orthocal_add_fuzzer(fuzz_exif orthocal::io)
add_custom_target(orthocal_fuzzers DEPENDS ${ORTHOCAL_FUZZERS})
