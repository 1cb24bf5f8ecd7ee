# An outside project that uses the installed hapnet package: what a user's own CMake project
# does. Built by tests/package/test_installed.sh against a staged install and a .deb's contents.
cmake_minimum_required(VERSION 3.22)
project(hapnet_consumer LANGUAGES CXX)
find_package(hapnet 0.1 REQUIRED)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE hapnet::modal hapnet::control hapnet::analysis
                                       hapnet::latency)
target_compile_features(consumer PRIVATE cxx_std_20)
