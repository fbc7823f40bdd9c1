# knotstream_target_defaults(<target>): warnings, and the floating-point contract.
#
# -ffp-contract=off: the encoder proves the error bound with the decoder's own arithmetic, so both
# must round identically on every machine; fused multiply-add would let GCC on ARM64 (where it
# contracts by default) produce other values than x86-64. No -ffast-math anywhere.
#
# -fno-tree-slp-vectorize (GCC): GCC 12.2 at -O2 vectorises two adjacent double->float->double
# roundings into lanes and drops the rounding (repro: docs/notes/gcc12-slp-float-rounding.cpp). The
# codec's exactness depends on that rounding, so SLP vectorisation is off for all our code.
function(knotstream_target_defaults target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic -ffp-contract=off)
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
    target_compile_options(${target} PRIVATE -fno-tree-slp-vectorize)
  endif()
  if(KNOTSTREAM_WERROR)
    target_compile_options(${target} PRIVATE -Werror)
  endif()
endfunction()

# knotstream_add_test(<name> SOURCES ... LIBS ... [PROPERTIES <ctest property> <value> ...]): one
# GoogleTest binary, registered with ctest; PROPERTIES (e.g. TIMEOUT, LABELS) go on each of its tests.
function(knotstream_add_test name)
  cmake_parse_arguments(arg "" "" "SOURCES;LIBS;PROPERTIES" ${ARGN})
  add_executable(${name} ${arg_SOURCES})
  knotstream_target_defaults(${name})
  target_link_libraries(${name} PRIVATE ${arg_LIBS} knotstream::test_support GTest::gtest GTest::gtest_main)
  include(GoogleTest)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60
                       PROPERTIES ENVIRONMENT "KNOTSTREAM_CORPUS_DIR=${KNOTSTREAM_CORPUS_DIR}" ${arg_PROPERTIES})
endfunction()
