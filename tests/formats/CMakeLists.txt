knotstream_add_test(formats_test
  SOURCES
    c3d_reference_test.cpp
    c3d_corpus_test.cpp
    c3d_hostile_test.cpp
    c3d_roundtrip_test.cpp
    c3d_org_suite_test.cpp
    c3d_trial_test.cpp
    c3d_trial_roundtrip_test.cpp
    trc_test.cpp
    csv_test.cpp
    load_test.cpp
    test_files.cpp
  LIBS knotstream::formats nlohmann_json::nlohmann_json)

# Replaces the global operator new to count allocations, so it runs in a binary of its own.
knotstream_add_test(formats_alloc_test
  SOURCES alloc_test.cpp test_files.cpp
  LIBS knotstream::formats)
# The CSV test reads back the CSV test vectors of docs/test-vectors/.
target_compile_definitions(formats_test PRIVATE KNOTSTREAM_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
