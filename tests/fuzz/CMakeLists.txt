# libFuzzer harnesses (clang only; deploy/fuzz.sh configures build-fuzz with the libraries
# instrumented: -fsanitize=fuzzer-no-link,address,undefined).
function(hapnet_fuzzer name)
  cmake_parse_arguments(ARG "" "" "DEPS" ${ARGN})
  add_executable(${name} ${name}.cpp)
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} hapnet_warnings)
  target_compile_options(${name} PRIVATE -fsanitize=fuzzer)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  target_compile_definitions(${name} PRIVATE
    HAPNET_FUZZ_SCENARIO="${PROJECT_SOURCE_DIR}/deploy/scenarios/paper.yaml")
endfunction()

hapnet_fuzzer(fuzz_recording_csv DEPS hapnet::record)
hapnet_fuzzer(fuzz_yaml_configs DEPS hapnet::app hapnet::analyzer_app hapnet::vdrives)
hapnet_fuzzer(fuzz_can DEPS hapnet::drive hapnet::vdrives)
hapnet_fuzzer(fuzz_cannelloni DEPS hapnet::can)
hapnet_fuzzer(fuzz_state_sample DEPS hapnet::link hapnet::control)
hapnet_fuzzer(fuzz_telemetry_batch DEPS hapnet::dds hapnet::analysis)
