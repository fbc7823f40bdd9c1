knotstream_add_test(daemon_tests
  SOURCES client_protocol_test.cpp config_test.cpp delivery_test.cpp glob_test.cpp latency_histogram_test.cpp
          peer_address_test.cpp stall_watch_test.cpp
  LIBS knotstream::daemon knotstream::protocol)
target_compile_definitions(daemon_tests PRIVATE
  KNOTSTREAM_EXAMPLE_CONFIG="${PROJECT_SOURCE_DIR}/systemd/knotstreamd.toml")

# Integration tests: the server on 127.0.0.1 port 0, the replay of the bundled recording.
knotstream_add_test(daemon_server_tests
  SOURCES counters_test.cpp server_test.cpp spool_test.cpp
  LIBS knotstream::daemon_shell knotstream::formats knotstream::codec knotstream::protocol
  PROPERTIES TIMEOUT 120)
target_compile_definitions(daemon_server_tests PRIVATE KNOTSTREAM_DOCS_DIR="${PROJECT_SOURCE_DIR}/docs")

# knotstreamd as a process: notify socket, signals, kill -9, --help.
knotstream_add_test(daemon_process_tests
  SOURCES process_test.cpp check_config_test.cpp
  LIBS knotstream::daemon_shell knotstream::protocol
  PROPERTIES TIMEOUT 120)
target_compile_definitions(daemon_process_tests PRIVATE KNOTSTREAMD_PATH="$<TARGET_FILE:knotstreamd>")
add_dependencies(daemon_process_tests knotstreamd)
# The recorder of the command-line tool against the daemon.
target_compile_definitions(daemon_process_tests PRIVATE KNOTSTREAM_TOOL_PATH="$<TARGET_FILE:knotstream>")
add_dependencies(daemon_process_tests knotstream)

# Device unplug/replug through the emulator: knotstream-sim on a pty -> knotstreamd's serial
# source -> a recorder. Processes, so bounded by ctest's TIMEOUT (and a watchdog inside).
knotstream_add_test(daemon_device_tests
  SOURCES device_unplug_test.cpp
  LIBS knotstream::daemon_shell knotstream::protocol knotstream::codec knotstream::formats
  PROPERTIES TIMEOUT 120)
target_compile_definitions(daemon_device_tests PRIVATE KNOTSTREAMD_PATH="$<TARGET_FILE:knotstreamd>"
                           KNOTSTREAM_SIM_PATH="$<TARGET_FILE:knotstream-sim>")
add_dependencies(daemon_device_tests knotstreamd knotstream-sim)

# The installed unit passes systemd-analyze verify (package.installed_unit_verifies in
# tests/CMakeLists.txt), and the check fails on a bad unit (tests/daemon/bad.service). Skipped
# (exit 77) where systemd-analyze is not installed.
add_test(NAME daemon.systemd_verify_rejects_a_bad_unit
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/verify_unit.sh ${CMAKE_CURRENT_SOURCE_DIR}/bad.service
                 $<TARGET_FILE:knotstreamd>)
set_tests_properties(daemon.systemd_verify_rejects_a_bad_unit PROPERTIES WILL_FAIL TRUE SKIP_RETURN_CODE 77)
