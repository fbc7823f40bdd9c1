# The pure device model, driven directly (bytes and device time in, bytes out).
knotstream_add_test(sim_device_tests
  SOURCES device_model_test.cpp
  LIBS knotstream::sim_device knotstream::formats)

# knotstream-sim as a process on its pty.
knotstream_add_test(sim_program_tests
  SOURCES sim_program_test.cpp
  LIBS knotstream::packets
  PROPERTIES TIMEOUT 120)
target_compile_definitions(sim_program_tests PRIVATE KNOTSTREAM_SIM_EXE="$<TARGET_FILE:knotstream-sim>")
add_dependencies(sim_program_tests knotstream-sim)
