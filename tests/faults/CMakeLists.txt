# The fault suite (issue #8): knotstreamd, knotstream-sim and `knotstream record` as processes,
# faults injected from outside (device faults, SIGKILL, cut sockets, a full disk, a client flood).
# Each test states what it injected and checks that what was lost equals what was reported lost.
# Bounded twice: ctest's TIMEOUT, and a watchdog inside each test that names the one that hung.
knotstream_add_test(fault_tests
  SOURCES emulator_faults_test.cpp recorder_kill_test.cpp network_cut_test.cpp daemon_kill_test.cpp
          disk_full_test.cpp client_flood_test.cpp
  LIBS knotstream::daemon_shell knotstream::protocol knotstream::codec knotstream::formats knotstream::packets
  PROPERTIES TIMEOUT 150 LABELS faults RUN_SERIAL TRUE)
target_compile_definitions(fault_tests PRIVATE
  KNOTSTREAMD_PATH="$<TARGET_FILE:knotstreamd>"
  KNOTSTREAM_TOOL_PATH="$<TARGET_FILE:knotstream>"
  KNOTSTREAM_SIM_EXE="$<TARGET_FILE:knotstream-sim>")
add_dependencies(fault_tests knotstreamd knotstream knotstream-sim)
