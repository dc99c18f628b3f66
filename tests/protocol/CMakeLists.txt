# The codec's own sources are compiled in with ASan and UBSan so the fuzz
# tests catch any read or write outside a line or buffer.
add_executable(test_protocol codec_test.cpp protocol_doc_test.cpp
  ${HYDRO_PROTOCOL_DIR}/src/codec.cpp)
target_include_directories(test_protocol PRIVATE ${HYDRO_PROTOCOL_DIR}/include)
target_link_libraries(test_protocol PRIVATE GTest::gtest_main)
target_compile_definitions(test_protocol PRIVATE
  HYDRO_PROTOCOL_MD="${PROJECT_SOURCE_DIR}/firmware-bridge/PROTOCOL.md")
hydro_warnings(test_protocol)
set(sanitize -fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
target_compile_options(test_protocol PRIVATE ${sanitize})
target_link_options(test_protocol PRIVATE ${sanitize})
hydro_discover_tests(test_protocol)
