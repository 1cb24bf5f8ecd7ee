add_executable(hapnet-analyzer main.cpp)
target_link_libraries(hapnet-analyzer PRIVATE hapnet::analysis hapnet::live hapnet::analyzer_app hapnet::latency CLI11::CLI11
                      hapnet_warnings)
target_compile_definitions(hapnet-analyzer PRIVATE HAPNET_PLOT_SCRIPT_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
install(TARGETS hapnet-analyzer RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
