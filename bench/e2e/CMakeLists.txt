# e2e_bench: the whole product under load (docs/performance.md). Not a Google Benchmark program:
# it starts knotstreamd as a process, replays a recording built from the corpus, connects N
# in-process clients over loopback and writes a JSON result and SVG plots. run_e2e.sh drives it.
add_library(e2e_report OBJECT report.cpp)
knotstream_target_defaults(e2e_report)
target_link_libraries(e2e_report PUBLIC nlohmann_json::nlohmann_json)

add_executable(e2e_bench
  e2e_main.cpp
  e2e_results.cpp
  daemon_process.cpp
  e2e_client.cpp
)
knotstream_target_defaults(e2e_bench)
target_link_libraries(e2e_bench PRIVATE
  e2e_report e2e_tiles knotstream::client knotstream::session knotstream::codec knotstream::formats
  CLI11::CLI11 nlohmann_json::nlohmann_json Boost::headers)
target_compile_definitions(e2e_bench PRIVATE
  KNOTSTREAM_DEFAULT_CORPUS_DIR="${KNOTSTREAM_CORPUS_DIR}"
  KNOTSTREAMD_DEFAULT_PATH="$<TARGET_FILE:knotstreamd>")
add_dependencies(e2e_bench knotstreamd)

# live_decode_count: one live client's decoding of the stress stream (docs/performance.md,
# "Client decoding"); callgrind counts its decode_all alone.
add_library(e2e_tiles OBJECT tiled_recording.cpp)
knotstream_target_defaults(e2e_tiles)
target_link_libraries(e2e_tiles PUBLIC knotstream::core)
add_executable(live_decode_count live_decode_count.cpp)
knotstream_target_defaults(live_decode_count)
target_link_libraries(live_decode_count PRIVATE
  e2e_tiles knotstream::session knotstream::daemon knotstream::formats)
target_compile_definitions(live_decode_count PRIVATE
  KNOTSTREAM_DEFAULT_CORPUS_DIR="${KNOTSTREAM_CORPUS_DIR}")

# loopback_floor: the machine's own scheduling + loopback TCP latency in the stress scenario's
# shape, no knotstream code in the path (docs/performance.md, "The platform's floor").
find_package(Threads REQUIRED)
add_executable(loopback_floor loopback_floor.cpp)
knotstream_target_defaults(loopback_floor)
target_link_libraries(loopback_floor PRIVATE e2e_report CLI11::CLI11 Threads::Threads)

# One cheap smoke run (3 s of the gait scenario): it completes, every client decoded frames, and no
# sample is outside the error bound. The figures themselves are not asserted (docs/performance.md).
if(KNOTSTREAM_BUILD_TESTS)
  add_test(NAME e2e.gait_smoke
           COMMAND e2e_bench --scenario gait --duration 3 --warmup 1
                   --out ${CMAKE_CURRENT_BINARY_DIR}/smoke --check)
  set_tests_properties(e2e.gait_smoke PROPERTIES
    TIMEOUT 90 LABELS "e2e;smoke"
    ENVIRONMENT "KNOTSTREAM_CORPUS_DIR=${KNOTSTREAM_CORPUS_DIR}")
endif()
