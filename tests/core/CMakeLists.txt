knotstream_add_test(core_tests SOURCES result_test.cpp trajectory_test.cpp units_test.cpp LIBS knotstream::core)
