add_library(knotstream_test_support STATIC corpus.cpp)
add_library(knotstream::test_support ALIAS knotstream_test_support)
target_include_directories(knotstream_test_support PUBLIC include)
target_link_libraries(knotstream_test_support PUBLIC GTest::gtest)
target_compile_definitions(knotstream_test_support PRIVATE
  KNOTSTREAM_DEFAULT_CORPUS_DIR="${KNOTSTREAM_CORPUS_DIR}"
  KNOTSTREAM_BUNDLED_RECORDING="${PROJECT_SOURCE_DIR}/sim/data/Capture0002.c3d")
knotstream_target_defaults(knotstream_test_support)
