# Google Benchmark suite (HAPNET_BUILD_BENCHMARKS). Timing only: the benchmarks are not CTest
# tests, except bench_smoke, which runs each binary very briefly to prove it still works.
# Full run with the offline analyzer comparison: tests/bench/run_benchmarks.sh BUILD_DIR
find_package(benchmark REQUIRED)

set(HAPNET_BENCHMARKS)
function(hapnet_benchmark name)
  cmake_parse_arguments(ARG "" "" "DEPS" ${ARGN})
  add_executable(${name} ${name}.cpp)
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} benchmark::benchmark hapnet_warnings)
  target_compile_definitions(${name} PRIVATE
    HAPNET_SCENARIO_DIR="${PROJECT_SOURCE_DIR}/deploy/scenarios")
  set(HAPNET_BENCHMARKS ${HAPNET_BENCHMARKS} ${name} PARENT_SCOPE)
endfunction()

hapnet_benchmark(bench_control DEPS hapnet::control hapnet::sim)
hapnet_benchmark(bench_modal DEPS hapnet::modal)
hapnet_benchmark(bench_sim DEPS hapnet::sim hapnet::record)
hapnet_benchmark(bench_dashboard DEPS hapnet::dashboard hapnet::modal)
hapnet_benchmark(bench_analyzer DEPS hapnet::analysis hapnet::dashboard hapnet::record)

# A target to build just the benchmarks (plus the tools run_benchmarks.sh compares).
add_custom_target(benchmarks DEPENDS ${HAPNET_BENCHMARKS} hapnet-sim hapnet-analyzer)

# bench_smoke: every binary with a tiny min_time and a filter that picks its fast cases.
set(_smoke_filter_bench_control "BM_ControlCycle/5$|BM_LockstepStep/start_ms:0$")
set(_smoke_filter_bench_modal "BM_ModalAnalyze/N:5$|BM_DfsForward/N:16$")
set(_smoke_filter_bench_sim "BM_Sim/paper_first_1s")
set(_smoke_filter_bench_dashboard "BM_FeedPairAndNode")
set(_smoke_filter_bench_analyzer "BM_RecordingRow|BM_AnalyzerPair/what:7")
set(_smoke_commands)
foreach(b IN LISTS HAPNET_BENCHMARKS)
  list(APPEND _smoke_commands
       "'$<TARGET_FILE:${b}>' --benchmark_min_time=0.01 '--benchmark_filter=${_smoke_filter_${b}}'")
endforeach()
list(JOIN _smoke_commands " && " _smoke_script)
add_test(NAME bench_smoke COMMAND /bin/sh -ec "${_smoke_script}")
set_tests_properties(bench_smoke PROPERTIES LABELS "bench" TIMEOUT 60)
