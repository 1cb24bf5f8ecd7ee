cmake_minimum_required(VERSION 3.22)
project(hapnet VERSION 0.1.0 LANGUAGES C CXX
        DESCRIPTION "Networked bilateral haptics with DFS spatial modal analysis")

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(HAPNET_BUILD_TESTS "Build the GoogleTest suite" ON)
option(HAPNET_BUILD_BENCHMARKS "Build the Google Benchmark suite" ON)
option(HAPNET_STRICT "Treat compiler warnings as errors" OFF)
option(HAPNET_SANITIZE "Build with address and undefined-behaviour sanitizers" OFF)
option(HAPNET_FUZZ "Build the libFuzzer harnesses (clang; see deploy/fuzz.sh)" OFF)
option(HAPNET_TSAN "Build with the thread sanitizer (see deploy/sanitize.sh)" OFF)
option(HAPNET_INTEROP "Build the Fast DDS interoperability peer where Fast DDS is installed" ON)

include(GNUInstallDirs)
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(yaml-cpp REQUIRED)
find_package(CLI11 REQUIRED)
find_package(spdlog REQUIRED)
find_package(CycloneDDS REQUIRED)
find_package(Threads REQUIRED)
find_package(nlohmann_json 3 REQUIRED)  # statistics JSON
find_package(OpenSSL REQUIRED)   # DDS Security: checks credentials before Cyclone loads them

# Warnings for every hapnet target, errors under HAPNET_STRICT.
add_library(hapnet_warnings INTERFACE)
target_compile_options(hapnet_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow -Wconversion
                       -Wno-sign-conversion -Wnon-virtual-dtor -Wold-style-cast
                       $<$<BOOL:${HAPNET_STRICT}>:-Werror>)
if(HAPNET_SANITIZE)
  target_compile_options(hapnet_warnings INTERFACE -fsanitize=address,undefined -fno-omit-frame-pointer)
  target_link_options(hapnet_warnings INTERFACE -fsanitize=address,undefined)
endif()
if(HAPNET_TSAN)
  target_compile_options(hapnet_warnings INTERFACE -fsanitize=thread -fno-omit-frame-pointer)
  target_link_options(hapnet_warnings INTERFACE -fsanitize=thread)
endif()
if(HAPNET_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "HAPNET_FUZZ needs clang (libFuzzer): -DCMAKE_CXX_COMPILER=clang++")
  endif()
  # Every hapnet library instrumented for coverage and memory errors; the harnesses link the
  # fuzzer's main (tests/fuzz).
  target_compile_options(hapnet_warnings INTERFACE -fsanitize=fuzzer-no-link,address,undefined
                         -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
  target_link_options(hapnet_warnings INTERFACE -fsanitize=address,undefined)
endif()

add_subdirectory(idl)
add_subdirectory(common)
add_subdirectory(analyzer)
add_subdirectory(master)
add_subdirectory(slave)

if(HAPNET_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(HAPNET_FUZZ)
  add_subdirectory(tests/fuzz)
endif()

# Data beside the binaries: <prefix>/share/hapnet/{scenarios,plot_modes.py}, docs in share/doc.
install(DIRECTORY deploy/scenarios deploy/config deploy/dds DESTINATION ${CMAKE_INSTALL_DATADIR}/hapnet)
install(FILES README.md docs/control.md docs/scenarios.md DESTINATION ${CMAKE_INSTALL_DOCDIR})
install(PROGRAMS analyzer/plot_modes.py analyzer/plot_sweep.py analyzer/plot_latency.py
                 deploy/can-up.sh deploy/vcan-up.sh DESTINATION ${CMAKE_INSTALL_DATADIR}/hapnet)

# Prefix-dependent files, generated into the build folder with absolute paths
# (cmake/HapnetDeploy.cmake): the per-host configs for /etc/hapnet, the systemd units, and the
# .deb's conffiles. For prefix /usr: /usr/bin, /etc/hapnet, /usr/share/hapnet.
list(APPEND CMAKE_MODULE_PATH ${PROJECT_SOURCE_DIR}/cmake)
include(HapnetDeploy)

# systemd units (real-time settings, restart policy, ordering after network and CAN).
install(FILES ${HAPNET_SYSTEMD_UNITS} DESTINATION lib/systemd/system)
# Per-host configs (deploy/two-host/ with the scenario path made absolute): absolute DESTINATION,
# so that prefix /usr gives /etc/hapnet. Credentials go beside them, into security/.
install(FILES ${HAPNET_ETC_FILES} DESTINATION ${HAPNET_ETC_DIR})
# The two-host configs as in the source tree (relative paths), and netns.sh (executable).
# Never credentials a developer made in the source tree (deploy/two-host/security/).
install(DIRECTORY deploy/two-host DESTINATION ${CMAKE_INSTALL_DATADIR}/hapnet USE_SOURCE_PERMISSIONS
        PATTERN security EXCLUDE)
install(PROGRAMS deploy/security/make-credentials.sh DESTINATION ${CMAKE_INSTALL_DATADIR}/hapnet/security)

# The CMake package: hapnetConfig.cmake, its version file and the exported targets.
include(CMakePackageConfigHelpers)
set(HAPNET_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/hapnet)
configure_package_config_file(cmake/hapnetConfig.cmake.in
  ${PROJECT_BINARY_DIR}/hapnetConfig.cmake INSTALL_DESTINATION ${HAPNET_CMAKE_DIR})
write_basic_package_version_file(${PROJECT_BINARY_DIR}/hapnetConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/hapnetConfig.cmake ${PROJECT_BINARY_DIR}/hapnetConfigVersion.cmake
        DESTINATION ${HAPNET_CMAKE_DIR})
install(EXPORT hapnetTargets NAMESPACE hapnet:: DESTINATION ${HAPNET_CMAKE_DIR})
# The API reference (Doxygen from Debian): cmake --build build --target docs; fails on warnings.
find_package(Doxygen)
if(DOXYGEN_FOUND)
  set(DOXY_OUT ${PROJECT_BINARY_DIR}/docs)
  set(DOXY_INPUT "")
  set(DOXY_STRIP_INC "")
  foreach(lib config modal control record analysis latency)
    string(APPEND DOXY_INPUT " ${PROJECT_SOURCE_DIR}/common/${lib}/include")
    string(APPEND DOXY_STRIP_INC " ${PROJECT_SOURCE_DIR}/common/${lib}/include")
  endforeach()
  configure_file(docs/Doxyfile.in ${DOXY_OUT}/Doxyfile @ONLY)
  add_custom_target(docs COMMAND ${DOXYGEN_EXECUTABLE} ${DOXY_OUT}/Doxyfile
                    COMMAND ${CMAKE_COMMAND} -E echo "API reference: ${DOXY_OUT}/html/index.html"
                    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR} VERBATIM
                    COMMENT "Doxygen: the API reference of the exported libraries")
endif()
# A .deb: in a build folder configured with -DCMAKE_INSTALL_PREFIX=/usr,
#   cpack -G DEB
# The units and /etc/hapnet configs hold the configured absolute paths, so a folder configured
# for another prefix (the default /usr/local) cannot make a correct package:
# cmake/HapnetCPackOptions.cmake refuses it. The DEB generator installs with DESTDIR, so the
# absolute /etc/hapnet destination lands at /etc/hapnet in the package; those files are conffiles.
set(CPACK_PACKAGE_NAME hapnet)
set(CPACK_PACKAGE_CONTACT "hapnet developers <hapnet@invalid>")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "${PROJECT_DESCRIPTION}")
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
# Stage every generator's install with DESTDIR (DEB does so anyway): without it, an archive
# generator (plain `cpack`: STGZ, TGZ, TZ) writes the absolute /etc/hapnet files into the live
# /etc of the machine running cpack instead of into the package.
set(CPACK_SET_DESTDIR ON)
set(CPACK_HAPNET_CONFIGURED_PREFIX "${CMAKE_INSTALL_PREFIX}")
set(CPACK_PROJECT_CONFIG_FILE ${PROJECT_SOURCE_DIR}/cmake/HapnetCPackOptions.cmake)
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
set(CPACK_DEBIAN_PACKAGE_DEPENDS "python3-matplotlib, python3-numpy")
# What find_package(hapnet) needs from an outside project (cmake/hapnetConfig.cmake.in): the
# headers of Eigen and yaml-cpp. Recommended, not required: the tools run without them.
set(CPACK_DEBIAN_PACKAGE_RECOMMENDS "libeigen3-dev, libyaml-cpp-dev, cmake")
set(CPACK_DEBIAN_PACKAGE_CONTROL_EXTRA ${HAPNET_DEB_CONFFILES})
set(CPACK_DEBIAN_PACKAGE_CONTROL_STRICT_PERMISSION ON)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
include(CPack)
