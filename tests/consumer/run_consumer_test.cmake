# ctest driver: configure, build and run tests/consumer against the knotstream package.
# MODE=install     stage the knotstream_dev install component under STAGE and find it there
# MODE=build_tree  find it in the build tree itself (export(), knotstream_DIR=BUILD_DIR)
# The consumer decodes KSR (a test vector) and compares it with CSV (its expected decode), then
# reads the first frames of a live session from KNOTSTREAMD replaying KSR (defaults otherwise).
# Other arguments: BUILD_DIR STAGE CONSUMER_SOURCE CONSUMER_BUILD CXX CXX_FLAGS LINKER_FLAGS
# BUILD_TYPE GENERATOR KSR CSV KNOTSTREAMD.
function(run)
  execute_process(COMMAND ${ARGV} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "failed (${rc}): ${ARGV}\n${out}\n${err}")
  endif()
endfunction()

file(REMOVE_RECURSE "${CONSUMER_BUILD}")
if(MODE STREQUAL "install")
  file(REMOVE_RECURSE "${STAGE}")
  run(${CMAKE_COMMAND} --install "${BUILD_DIR}" --prefix "${STAGE}" --component knotstream_dev)
  file(GLOB _configs "${STAGE}/lib*/cmake/knotstream/knotstreamConfig.cmake"
       "${STAGE}/lib/*/cmake/knotstream/knotstreamConfig.cmake")
  if(NOT _configs)
    message(FATAL_ERROR "knotstreamConfig.cmake was not installed under ${STAGE}")
  endif()
  # Only the package: no program, systemd file or test binary in the knotstream_dev component.
  file(GLOB_RECURSE _staged RELATIVE "${STAGE}" "${STAGE}/*")
  foreach(_f IN LISTS _staged)
    if(NOT _f MATCHES "^(include/knotstream/(core|codec|protocol|session|client)/[a-z_0-9]+\\.hpp|lib[^/]*/(.*/)?(libknotstream_(core|codec|protocol|session|client)\\.(a|so[.0-9]*)|cmake/knotstream/knotstream[A-Za-z-]*\\.cmake))$")
      message(FATAL_ERROR "unexpected file in the knotstream_dev component: ${_f}")
    endif()
  endforeach()
  set(_find "-DCMAKE_PREFIX_PATH=${STAGE}")
elseif(MODE STREQUAL "build_tree")
  set(_find "-Dknotstream_DIR=${BUILD_DIR}")
else()
  message(FATAL_ERROR "MODE must be install or build_tree, not '${MODE}'")
endif()
run(${CMAKE_COMMAND} -S "${CONSUMER_SOURCE}" -B "${CONSUMER_BUILD}" -G "${GENERATOR}" "${_find}"
    "-DCMAKE_FIND_PACKAGE_NO_PACKAGE_REGISTRY=ON"
    "-DCMAKE_CXX_COMPILER=${CXX}" "-DCMAKE_BUILD_TYPE=${BUILD_TYPE}"
    "-DCMAKE_CXX_FLAGS=${CXX_FLAGS}" "-DCMAKE_EXE_LINKER_FLAGS=${LINKER_FLAGS}")
run(${CMAKE_COMMAND} --build "${CONSUMER_BUILD}")
run("${CONSUMER_BUILD}/consumer" "${KSR}" "${CSV}" "${KNOTSTREAMD}" "${CONSUMER_BUILD}/knotstreamd.log")
message(STATUS "consumer built against the package (${MODE}) and ran")
