# The install layout and the Debian packaging metadata (cmake/packaging.cmake,
# scripts/packaging/); the package build itself is scripts/package.sh.
add_test(NAME packaging.install_tree
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/install_tree_test.sh ${CMAKE_BINARY_DIR} ${PROJECT_SOURCE_DIR}
                 ${PROJECT_VERSION})
