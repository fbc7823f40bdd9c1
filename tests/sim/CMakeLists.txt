knotstream_add_test(sim_tests
  SOURCES device_model_test.cpp sim_program_test.cpp
  LIBS knotstream::sim_core knotstream::formats
  PROPERTIES TIMEOUT 120)
target_compile_definitions(sim_tests PRIVATE KNOTSTREAM_SIM_EXE="$<TARGET_FILE:knotstream-sim>")
add_dependencies(sim_tests knotstream-sim)
