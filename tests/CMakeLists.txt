# Tests mirror the source tree: one binary per module, each linking only that module.
add_subdirectory(support)
add_subdirectory(architecture)
foreach(_dir core formats codec protocol session client drivers sim daemon tools faults spec)
  add_subdirectory(${_dir})
endforeach()

# The CMake package (KNOTSTREAM_INSTALL): tests/consumer, a project outside the tree, is built with
# find_package(knotstream) against an install staged from this build and against the build tree.
if(KNOTSTREAM_INSTALL)
  foreach(_mode install build_tree)
    add_test(NAME package.find_package_consumer_${_mode}
             COMMAND ${CMAKE_COMMAND}
                     -DMODE=${_mode}
                     -DBUILD_DIR=${PROJECT_BINARY_DIR}
                     -DSTAGE=${CMAKE_CURRENT_BINARY_DIR}/package_stage
                     -DCONSUMER_SOURCE=${CMAKE_CURRENT_SOURCE_DIR}/consumer
                     -DCONSUMER_BUILD=${CMAKE_CURRENT_BINARY_DIR}/package_consumer_${_mode}
                     -DCXX=${CMAKE_CXX_COMPILER}
                     "-DCXX_FLAGS=${CMAKE_CXX_FLAGS}"
                     "-DLINKER_FLAGS=${CMAKE_EXE_LINKER_FLAGS}"
                     -DBUILD_TYPE=${CMAKE_BUILD_TYPE}
                     -DGENERATOR=${CMAKE_GENERATOR}
                     -P ${CMAKE_CURRENT_SOURCE_DIR}/consumer/run_consumer_test.cmake)
    set_tests_properties(package.find_package_consumer_${_mode} PROPERTIES TIMEOUT 300)
  endforeach()
endif()
