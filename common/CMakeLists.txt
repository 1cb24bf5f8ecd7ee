# One library per concern; public headers under <concern>/include/hapnet/<concern>/.
function(hapnet_library name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_library(hapnet_${name} STATIC ${ARG_SOURCES})
  add_library(hapnet::${name} ALIAS hapnet_${name})
  target_include_directories(hapnet_${name} PUBLIC
    $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/${name}/include>
    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  target_link_libraries(hapnet_${name} PUBLIC ${ARG_DEPS} PRIVATE $<BUILD_INTERFACE:hapnet_warnings>)
  set_target_properties(hapnet_${name} PROPERTIES POSITION_INDEPENDENT_CODE ON EXPORT_NAME ${name})
endfunction()

hapnet_library(config SOURCES config/yaml_reader.cpp config/files.cpp DEPS yaml-cpp)
hapnet_library(modal SOURCES modal/dfs.cpp modal/indices.cpp DEPS Eigen3::Eigen)
hapnet_library(control SOURCES control/observers.cpp control/bilateral.cpp control/side_controller.cpp
               control/supervisor.cpp control/bilateral_cycle.cpp control/delay_compensation.cpp
               control/model_mediation.cpp control/deadband.cpp control/modal_control.cpp
               DEPS hapnet::modal)
# The YAML readers of the control settings (headers beside control's); control itself stays
# free of YAML.
add_library(hapnet_control_yaml STATIC control/control_yaml.cpp)
add_library(hapnet::control_yaml ALIAS hapnet_control_yaml)
target_link_libraries(hapnet_control_yaml PUBLIC hapnet::control hapnet::config
                      PRIVATE hapnet_warnings)
set_target_properties(hapnet_control_yaml PROPERTIES POSITION_INDEPENDENT_CODE ON)
hapnet_library(latency SOURCES latency/histogram.cpp latency/latency.cpp latency/record.cpp
               latency/report.cpp)
hapnet_library(link SOURCES link/sequence.cpp link/peer_inbox.cpp link/in_process_link.cpp
               link/telemetry_sink.cpp
               DEPS hapnet::control hapnet::latency)
hapnet_library(record SOURCES record/recording_csv.cpp DEPS hapnet::modal)
hapnet_library(analysis SOURCES analysis/offline.cpp analysis/summary.cpp analysis/direction_change.cpp
               DEPS hapnet::modal hapnet::record hapnet::config Threads::Threads)
hapnet_library(can SOURCES can/cannelloni.cpp can/canopen.cpp can/busload.cpp can/transport.cpp)
# The hardware interface and the CiA 402 drives on CAN: no simulation in this path.
hapnet_library(drive SOURCES drive/can_drive.cpp DEPS hapnet::modal hapnet::can hapnet::latency)
hapnet_library(sim SOURCES sim/plant.cpp sim/scenario.cpp sim/lockstep.cpp sim/recorder.cpp
               sim/sweep.cpp sim/simulated_drive.cpp
               DEPS hapnet::control hapnet::control_yaml hapnet::link hapnet::config hapnet::record
                    hapnet::drive hapnet::analysis)
target_compile_definitions(hapnet_analysis PRIVATE
  HAPNET_SOURCE_PLOT_SCRIPT="${PROJECT_SOURCE_DIR}/analyzer/plot_modes.py")

add_executable(hapnet-sim sim/tool/hapnet_sim_main.cpp)
target_link_libraries(hapnet-sim PRIVATE hapnet::sim hapnet::analysis CLI11::CLI11 hapnet_warnings)
install(TARGETS hapnet-sim RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

hapnet_library(dds SOURCES dds/dds.cpp dds/dds_config.cpp dds/security.cpp dds/peer_watch.cpp
               dds/peer_link.cpp dds/telemetry.cpp
               DEPS hapnet::msg hapnet::config hapnet::link OpenSSL::Crypto spdlog::spdlog)
# Real-time primitives: absolute-deadline loop timing, SCHED_FIFO and memory locking.
hapnet_library(rt SOURCES rt/realtime.cpp DEPS Threads::Threads)
hapnet_library(node SOURCES node/telemetry.cpp node/loop_runner.cpp
               node/node_config.cpp node/bilateral_node.cpp
               DEPS hapnet::rt hapnet::control hapnet::control_yaml hapnet::link hapnet::latency
                    hapnet::drive hapnet::dds hapnet::can hapnet::config
                    nlohmann_json::nlohmann_json spdlog::spdlog Threads::Threads)
# The nodes' main(): command line and the choice of drive backend (CAN or simulated).
hapnet_library(app SOURCES app/node_main.cpp
               DEPS hapnet::node hapnet::drive hapnet::sim CLI11::CLI11 spdlog::spdlog)
# Live analysis over DDS (its header sits with the analysis headers): the analysis, the DDS
# telemetry path and the dashboard; neither the nodes nor the simulation.
add_library(hapnet_live STATIC analysis/live.cpp)
add_library(hapnet::live ALIAS hapnet_live)
target_link_libraries(hapnet_live PUBLIC hapnet::analysis hapnet::dds hapnet::rt hapnet::dashboard
                      PRIVATE hapnet_warnings)
# The analyzer's YAML (it may read a scenario file for the angles; the phase labels come with
# the master's telemetry).
add_library(hapnet_analyzer_app STATIC app/analyzer_config.cpp)
add_library(hapnet::analyzer_app ALIAS hapnet_analyzer_app)
target_include_directories(hapnet_analyzer_app PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/app/include>)
target_link_libraries(hapnet_analyzer_app PUBLIC hapnet::live hapnet::sim hapnet::dds
                      hapnet::config PRIVATE hapnet_warnings)
hapnet_library(vdrives SOURCES vdrives/virtual_drives.cpp DEPS hapnet::can hapnet::sim hapnet::config)
add_executable(hapnet-drives vdrives/tool/hapnet_drives_main.cpp)
target_link_libraries(hapnet-drives PRIVATE hapnet::vdrives CLI11::CLI11 hapnet_warnings)
install(TARGETS hapnet-drives RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
add_executable(hapnet-canplan can/tool/hapnet_canplan_main.cpp)
target_link_libraries(hapnet-canplan PRIVATE hapnet::can CLI11::CLI11 hapnet_warnings)
install(TARGETS hapnet-canplan RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
# The analyzer's live dashboard (cpp-httplib; the page under dashboard/web, Chart.js from
# Debian's libjs-chart.js).
find_package(PkgConfig REQUIRED)
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET GLOBAL cpp-httplib)
find_file(HAPNET_CHART_JS NAMES chart.min.js chart.umd.js PATHS /usr/share/javascript/chart.js
          NO_DEFAULT_PATH)
if(NOT HAPNET_CHART_JS)
  message(FATAL_ERROR "Chart.js not found: apt install libjs-chart.js (deploy/setup-deps.sh)")
endif()
hapnet_library(dashboard SOURCES dashboard/dashboard.cpp
               DEPS hapnet::analysis hapnet::config hapnet::control hapnet::record
                    PkgConfig::HTTPLIB nlohmann_json::nlohmann_json Threads::Threads)
target_compile_definitions(hapnet_dashboard PRIVATE
  HAPNET_DASHBOARD_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}/dashboard/web"
  HAPNET_CHART_JS="${HAPNET_CHART_JS}")
install(DIRECTORY dashboard/web/ DESTINATION ${CMAKE_INSTALL_DATADIR}/hapnet/dashboard)

# The CMake package (find_package(hapnet)): the libraries that make sense outside hapnet's own
# programs, with their public headers. See cmake/hapnetConfig.cmake.in.
set(HAPNET_EXPORTED config modal control record analysis latency)
# The headers of hapnet's own programs that sit beside them are left out: analysis/live.hpp
# (the live analyzer, with DDS and the dashboard) and control/control_yaml.hpp (the YAML readers,
# library control_yaml): neither library is exported, so their headers could not be used.
foreach(lib IN LISTS HAPNET_EXPORTED)
  install(DIRECTORY ${lib}/include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}
          PATTERN "live.hpp" EXCLUDE PATTERN "control_yaml.hpp" EXCLUDE)
  list(APPEND HAPNET_EXPORTED_TARGETS hapnet_${lib})
endforeach()
install(TARGETS ${HAPNET_EXPORTED_TARGETS} EXPORT hapnetTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})

# Python bindings (pybind11 from Debian) for Debian's own python3, which has numpy: the module
# hapnet (hapnet/__init__.py and the extension _hapnet) in <build>/python, installed (component
# "python") to Debian's dist-packages for the prefix.
option(HAPNET_PYTHON "Build the Python bindings (pybind11)" ON)
if(HAPNET_PYTHON)
  set(PYTHON_EXECUTABLE /usr/bin/python3 CACHE FILEPATH "Python for the bindings (Debian's)")
  find_package(pybind11 2.6 CONFIG REQUIRED)
  pybind11_add_module(_hapnet MODULE NO_EXTRAS python/hapnet_py.cpp)
  target_link_libraries(_hapnet PRIVATE hapnet::analysis hapnet::modal hapnet::record
                        $<BUILD_INTERFACE:hapnet_warnings>)
  set(HAPNET_PYTHON_DIR ${PROJECT_BINARY_DIR}/python)
  set_target_properties(_hapnet PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${HAPNET_PYTHON_DIR}/hapnet)
  configure_file(python/hapnet/__init__.py ${HAPNET_PYTHON_DIR}/hapnet/__init__.py COPYONLY)
  if(CMAKE_INSTALL_PREFIX STREQUAL "/usr")
    set(HAPNET_PYTHON_INSTALL_DIR lib/python3/dist-packages)
  else()
    execute_process(COMMAND ${PYTHON_EXECUTABLE} -c
                    "import sys; print('lib/python%d.%d/dist-packages' % sys.version_info[:2])"
                    OUTPUT_VARIABLE HAPNET_PYTHON_INSTALL_DIR OUTPUT_STRIP_TRAILING_WHITESPACE)
  endif()
  install(TARGETS _hapnet LIBRARY DESTINATION ${HAPNET_PYTHON_INSTALL_DIR}/hapnet
          COMPONENT python)
  install(FILES python/hapnet/__init__.py DESTINATION ${HAPNET_PYTHON_INSTALL_DIR}/hapnet
          COMPONENT python)
endif()
