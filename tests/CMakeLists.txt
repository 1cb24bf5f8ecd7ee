find_package(GTest REQUIRED)
include(GoogleTest)

# Counts heap allocations, for tests that prove a path does not allocate.
add_library(hapnet_alloc_counter STATIC support/alloc_counter.cpp)
target_include_directories(hapnet_alloc_counter PUBLIC support)
# The same instrumentation as the code under test: under a sanitizer, malloc is its own.
target_link_libraries(hapnet_alloc_counter PRIVATE hapnet_warnings)

function(hapnet_test name)
  cmake_parse_arguments(ARG "" "" "DEPS;LABELS;PROPERTIES" ${ARGN})
  add_executable(${name} ${name}.cpp)
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} GTest::gtest GTest::gtest_main hapnet_warnings)
  target_include_directories(${name} PRIVATE support)
  target_compile_definitions(${name} PRIVATE
    HAPNET_SCENARIO_DIR="${PROJECT_SOURCE_DIR}/deploy/scenarios"
    HAPNET_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data")
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 30 PROPERTIES LABELS "${ARG_LABELS}"
                       ${ARG_PROPERTIES})
endfunction()

hapnet_test(test_dfs DEPS hapnet::modal LABELS unit)
hapnet_test(test_indices DEPS hapnet::modal hapnet_alloc_counter LABELS unit)
hapnet_test(test_observers DEPS hapnet::control hapnet::sim LABELS physics)
hapnet_test(test_bilateral DEPS hapnet::control hapnet::sim hapnet::analysis hapnet_alloc_counter
            LABELS physics)
hapnet_test(test_cycle DEPS hapnet::control hapnet_alloc_counter LABELS physics)
hapnet_test(test_model_mediation DEPS hapnet::control hapnet_alloc_counter LABELS physics)
hapnet_test(test_alloc_counter DEPS hapnet_alloc_counter LABELS unit)
hapnet_test(test_paper_findings DEPS hapnet::sim hapnet::analysis LABELS physics)
hapnet_test(test_config DEPS hapnet::config hapnet::sim LABELS unit)
hapnet_test(test_recording DEPS hapnet::record hapnet::analysis LABELS unit)
hapnet_test(test_fifo DEPS hapnet::analysis hapnet_alloc_counter LABELS unit)
hapnet_test(test_node DEPS hapnet::app hapnet_alloc_counter LABELS unit)
hapnet_test(test_can DEPS hapnet::can hapnet::vdrives LABELS unit)
hapnet_test(test_can_drive DEPS hapnet::drive hapnet::vdrives hapnet::control hapnet_alloc_counter
            LABELS unit)
hapnet_test(test_latency DEPS hapnet::latency LABELS unit)
hapnet_test(test_analyzer_cli DEPS hapnet::record LABELS cli)
target_compile_definitions(test_analyzer_cli PRIVATE
  HAPNET_ANALYZER="$<TARGET_FILE:hapnet-analyzer>" HAPNET_SIM="$<TARGET_FILE:hapnet-sim>"
  HAPNET_MASTER="$<TARGET_FILE:hapnet-master>" HAPNET_SLAVE="$<TARGET_FILE:hapnet-slave>")
add_dependencies(test_analyzer_cli hapnet-analyzer hapnet-sim hapnet-master hapnet-slave)

if(HAPNET_BUILD_BENCHMARKS)
  add_subdirectory(bench)
endif()

add_subdirectory(integration)

add_subdirectory(socketcan)

# A participant that tries to publish at a secured slave (DDS Security tests).
add_executable(hapnet-test-intruder tools/dds_intruder.cpp)
target_link_libraries(hapnet-test-intruder PRIVATE hapnet::dds CLI11::CLI11 hapnet_warnings)
# A network delay made by the kernel (NFQUEUE) where it has no netem (test_network_delay.py).
# deploy/setup-deps.sh installs libnetfilter-queue-dev.
find_package(PkgConfig REQUIRED)
pkg_check_modules(NETFILTER_QUEUE REQUIRED IMPORTED_TARGET libnetfilter_queue)
add_executable(hapnet-test-netdelay tools/netdelay.cpp)
target_link_libraries(hapnet-test-netdelay PRIVATE PkgConfig::NETFILTER_QUEUE CLI11::CLI11
                      hapnet::latency hapnet::config nlohmann_json::nlohmann_json hapnet_warnings)
add_executable(hapnet-test-modes-echo tools/modes_echo.cpp)
target_link_libraries(hapnet-test-modes-echo PRIVATE hapnet::dds CLI11::CLI11 hapnet_warnings)
# The suite's two credential sets are made once per ctest run (4 s), not once per test process.
set(HAPNET_TEST_CREDENTIALS ${CMAKE_CURRENT_BINARY_DIR}/test-credentials)
add_test(NAME security_test_credentials
  COMMAND bash -c "rm -rf \"$1\" && for s in a b; do bash \"$0\" --out \"$1/$s\" --prefix t_ --domains 7 >/dev/null || exit 1; done"
          ${PROJECT_SOURCE_DIR}/deploy/security/make-credentials.sh ${HAPNET_TEST_CREDENTIALS})
set_tests_properties(security_test_credentials PROPERTIES
  FIXTURES_SETUP security_test_credentials LABELS unit)
hapnet_test(test_security DEPS hapnet::dds LABELS unit
            PROPERTIES FIXTURES_REQUIRED security_test_credentials)
target_compile_definitions(test_security PRIVATE
  HAPNET_MAKE_CREDENTIALS="${PROJECT_SOURCE_DIR}/deploy/security/make-credentials.sh"
  HAPNET_TEST_CREDENTIALS="${HAPNET_TEST_CREDENTIALS}")
hapnet_test(test_dds DEPS hapnet::dds LABELS unit)
hapnet_test(test_telemetry DEPS hapnet::dds LABELS unit)
hapnet_test(test_live DEPS hapnet::live hapnet::record LABELS unit)
hapnet_test(test_deadband DEPS hapnet::control LABELS unit)
hapnet_test(test_modal_control DEPS hapnet::control hapnet_alloc_counter LABELS unit)
hapnet_test(test_modal_paper DEPS hapnet::sim hapnet::analysis LABELS physics)
hapnet_test(test_deadband_cycle DEPS hapnet::control hapnet::sim hapnet_alloc_counter LABELS physics)
target_compile_definitions(test_dds PRIVATE
  HAPNET_LOOPBACK_XML="${PROJECT_SOURCE_DIR}/deploy/dds/cyclonedds-loopback.xml")
hapnet_test(test_dashboard DEPS hapnet::dashboard hapnet::modal LABELS unit)
# The installed package on its own (tests/package/test_installed.sh): an outside CMake project
# against a DESTDIR install, and the installed tools with the source and build trees hidden.
add_test(NAME installed_package
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/package/test_installed.sh --stage
                 ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR})
set_tests_properties(installed_package PROPERTIES LABELS "integration;package" TIMEOUT 300
                     RUN_SERIAL TRUE SKIP_RETURN_CODE 77)
# The Python bindings (pytest, Debian's python3 with numpy): against the C++ analyzer and NumPy.
if(HAPNET_PYTHON)
  add_test(NAME python_bindings
           COMMAND /usr/bin/python3 -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/python)
  set_tests_properties(python_bindings PROPERTIES LABELS unit TIMEOUT 180
    ENVIRONMENT "PYTHONPATH=${PROJECT_BINARY_DIR}/python;HAPNET_BUILD=${PROJECT_BINARY_DIR}")
endif()
# Every command in README.md and docs/*.md is run here, found in a CI script, or allowlisted
# with its reason; hapnet-* options checked against --help, named repo files against the tree.
add_test(NAME doc_commands
         COMMAND /usr/bin/python3 -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/docs)
set_tests_properties(doc_commands PROPERTIES LABELS cli TIMEOUT 120
  ENVIRONMENT "HAPNET_BUILD=${PROJECT_BINARY_DIR};HAPNET_SOURCE=${PROJECT_SOURCE_DIR};PYTHONDONTWRITEBYTECODE=1")
if(HAPNET_INTEROP)
  add_subdirectory(interop)
endif()
