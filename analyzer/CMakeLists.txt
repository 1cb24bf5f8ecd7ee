add_executable(hapnet-analyzer main.cpp)
target_link_libraries(hapnet-analyzer PRIVATE hapnet::analysis hapnet::live CLI11::CLI11 hapnet_warnings)
install(TARGETS hapnet-analyzer RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
