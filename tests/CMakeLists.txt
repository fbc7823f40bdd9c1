# Tests mirror the source tree: one binary per module, each linking only that module.
add_subdirectory(support)
add_subdirectory(architecture)
foreach(_dir core formats codec protocol session client drivers sim daemon tools faults spec)
  add_subdirectory(${_dir})
endforeach()

# The CMake package (KNOTSTREAM_INSTALL): tests/consumer, a project outside the tree, is built with
# find_package(knotstream) against an install staged from this build and against the build tree;
# it decodes a test vector to marker positions and reads a live session from knotstreamd, with
# the default client options.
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
                     -DKSR=${PROJECT_SOURCE_DIR}/docs/test-vectors/stream-v2.ksr
                     -DCSV=${PROJECT_SOURCE_DIR}/docs/test-vectors/stream-v2.csv
                     -DKNOTSTREAMD=$<TARGET_FILE:knotstreamd>
                     -P ${CMAKE_CURRENT_SOURCE_DIR}/consumer/run_consumer_test.cmake)
    set_tests_properties(package.find_package_consumer_${_mode} PROPERTIES TIMEOUT 300)
  endforeach()
endif()

# The whole install (KNOTSTREAM_INSTALL) under a prefix of its own, and with DESTDIR: every file
# under it, the unit's ExecStart the daemon it installed; then systemd-analyze verify of that unit
# (skipped, saying why, where systemd-analyze is not installed).
if(KNOTSTREAM_INSTALL)
  add_test(NAME package.install_prefix
           COMMAND ${CMAKE_COMMAND}
                   -DBUILD_DIR=${PROJECT_BINARY_DIR}
                   -DSTAGE=${CMAKE_CURRENT_BINARY_DIR}/install_stage
                   -DSTAGE_DESTDIR=${CMAKE_CURRENT_BINARY_DIR}/install_stage_destdir
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/consumer/run_install_test.cmake)
  set_tests_properties(package.install_prefix PROPERTIES TIMEOUT 300 FIXTURES_SETUP knotstream_installed)
  add_test(NAME package.installed_unit_verifies
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/daemon/verify_unit.sh
                   ${CMAKE_CURRENT_BINARY_DIR}/install_stage/lib/systemd/system/knotstreamd.service)
  set_tests_properties(package.installed_unit_verifies PROPERTIES
                       FIXTURES_REQUIRED knotstream_installed SKIP_RETURN_CODE 77)
endif()
