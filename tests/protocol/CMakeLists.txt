add_executable(test_protocol codec_test.cpp protocol_doc_test.cpp)
target_link_libraries(test_protocol PRIVATE hydro::protocol GTest::gtest_main)
target_compile_definitions(test_protocol PRIVATE
  HYDRO_PROTOCOL_MD="${PROJECT_SOURCE_DIR}/firmware-bridge/PROTOCOL.md")
hydro_warnings(test_protocol)
gtest_discover_tests(test_protocol)
