# The bridge and codec sources are compiled in with ASan and UBSan so the
# property test catches any read or write outside a buffer.
add_executable(test_firmware bridge_test.cpp bridge_read_test.cpp bridge_safety_test.cpp
  ${PROJECT_SOURCE_DIR}/firmware-bridge/firmware/src/bridge.cpp ${HYDRO_PROTOCOL_DIR}/src/codec.cpp)
target_include_directories(test_firmware PRIVATE
  ${PROJECT_SOURCE_DIR}/firmware-bridge/firmware/include ${HYDRO_PROTOCOL_DIR}/include)
target_link_libraries(test_firmware PRIVATE GTest::gtest_main)
hydro_warnings(test_firmware)
set(sanitize -fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
target_compile_options(test_firmware PRIVATE ${sanitize})
target_link_options(test_firmware PRIVATE ${sanitize})
hydro_discover_tests(test_firmware)
