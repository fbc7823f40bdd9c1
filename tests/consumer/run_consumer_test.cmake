# ctest driver: stage the knotstream_dev install component, then configure, build and run
# tests/consumer against it. Arguments: BUILD_DIR STAGE CONSUMER_SOURCE CONSUMER_BUILD CXX
# CXX_FLAGS LINKER_FLAGS BUILD_TYPE GENERATOR.
function(run)
  execute_process(COMMAND ${ARGV} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "failed (${rc}): ${ARGV}\n${out}\n${err}")
  endif()
endfunction()

file(REMOVE_RECURSE "${STAGE}" "${CONSUMER_BUILD}")
run(${CMAKE_COMMAND} --install "${BUILD_DIR}" --prefix "${STAGE}" --component knotstream_dev)
if(NOT EXISTS "${STAGE}/lib/cmake/knotstream/knotstreamConfig.cmake"
   AND NOT EXISTS "${STAGE}/lib64/cmake/knotstream/knotstreamConfig.cmake"
   AND NOT EXISTS "${STAGE}/lib/x86_64-linux-gnu/cmake/knotstream/knotstreamConfig.cmake")
  message(FATAL_ERROR "knotstreamConfig.cmake was not installed under ${STAGE}")
endif()
run(${CMAKE_COMMAND} -S "${CONSUMER_SOURCE}" -B "${CONSUMER_BUILD}" -G "${GENERATOR}"
    "-DCMAKE_PREFIX_PATH=${STAGE}" "-DCMAKE_CXX_COMPILER=${CXX}" "-DCMAKE_BUILD_TYPE=${BUILD_TYPE}"
    "-DCMAKE_CXX_FLAGS=${CXX_FLAGS}" "-DCMAKE_EXE_LINKER_FLAGS=${LINKER_FLAGS}")
run(${CMAKE_COMMAND} --build "${CONSUMER_BUILD}")
run("${CONSUMER_BUILD}/consumer")
message(STATUS "consumer built against ${STAGE} and ran")
