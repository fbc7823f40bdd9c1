# The knotstream command-line tool, end to end on real recordings.
add_test(NAME tools.compress_decode_every_corpus_recording_within_bound
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/compress_roundtrip.sh $<TARGET_FILE:knotstream>
                 ${KNOTSTREAM_CORPUS_DIR} ${PROJECT_SOURCE_DIR}/sim/data/Capture0002.c3d)

# `info`, `record`, `stats` and `tail` as processes: on recordings `compress` made from the corpus
# (and damaged copies), and against knotstreamd on loopback replaying a corpus recording.
knotstream_add_test(tools_tests
  SOURCES tool_test.cpp
  LIBS knotstream::formats nlohmann_json::nlohmann_json
  PROPERTIES TIMEOUT 300 LABELS tools)
target_compile_definitions(tools_tests PRIVATE
  KNOTSTREAM_TOOL_PATH="$<TARGET_FILE:knotstream>"
  KNOTSTREAMD_PATH="$<TARGET_FILE:knotstreamd>"
  KNOTSTREAM_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(tools_tests knotstream knotstreamd)

# `record` and `tail` as processes: how a recording stops and what the file then says, the
# summary against the file, an existing file, and addresses where no knotstream server is.
knotstream_add_test(record_tail_tests
  SOURCES record_tail_test.cpp
  LIBS nlohmann_json::nlohmann_json
  PROPERTIES TIMEOUT 300 LABELS tools)
target_compile_definitions(record_tail_tests PRIVATE
  KNOTSTREAM_TOOL_PATH="$<TARGET_FILE:knotstream>"
  KNOTSTREAMD_PATH="$<TARGET_FILE:knotstreamd>")
add_dependencies(record_tail_tests knotstream knotstreamd)

# The command-line contract of every program: units on every length, one table of exit statuses
# (docs/operations.md), frame numbers of a decoded C3D, warnings and messages, --version.
knotstream_add_test(tools_cli_tests
  SOURCES cli_contract_test.cpp ${PROJECT_SOURCE_DIR}/tests/formats/test_files.cpp
  LIBS knotstream::formats nlohmann_json::nlohmann_json
  PROPERTIES TIMEOUT 300 LABELS tools)
target_include_directories(tools_cli_tests PRIVATE ${PROJECT_SOURCE_DIR}/tests/formats)
target_compile_definitions(tools_cli_tests PRIVATE
  KNOTSTREAM_TOOL_PATH="$<TARGET_FILE:knotstream>"
  KNOTSTREAMD_PATH="$<TARGET_FILE:knotstreamd>"
  KNOTSTREAM_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(tools_cli_tests knotstream knotstreamd)

# A recording of two sessions (a daemon restarted under its recorder), made in the test by the
# session pipeline: the library's decode and replay of it, and `info` and `decode` as processes.
knotstream_add_test(tools_session_tests
  SOURCES multi_session_test.cpp
  LIBS knotstream::session knotstream::drivers knotstream::formats knotstream::protocol nlohmann_json::nlohmann_json
  PROPERTIES TIMEOUT 120 LABELS tools)
target_compile_definitions(tools_session_tests PRIVATE KNOTSTREAM_TOOL_PATH="$<TARGET_FILE:knotstream>")
add_dependencies(tools_session_tests knotstream)
