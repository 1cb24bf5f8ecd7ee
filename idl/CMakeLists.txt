# idlc generates hapnet.h / hapnet.c; hapnet::msg compiles them once for everyone.
idlc_generate(TARGET hapnet_idl FILES hapnet.idl DEFAULT_EXTENSIBILITY final)
add_library(hapnet_msg STATIC)
target_link_libraries(hapnet_msg PRIVATE hapnet_idl PUBLIC CycloneDDS::ddsc)
target_include_directories(hapnet_msg PUBLIC ${CMAKE_CURRENT_BINARY_DIR})
set_target_properties(hapnet_msg PROPERTIES POSITION_INDEPENDENT_CODE ON LINKER_LANGUAGE C)
add_library(hapnet::msg ALIAS hapnet_msg)
