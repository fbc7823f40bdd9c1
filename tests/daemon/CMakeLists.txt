knotstream_add_test(daemon_tests SOURCES config_test.cpp delivery_test.cpp LIBS knotstream::daemon)
target_compile_definitions(daemon_tests PRIVATE
  KNOTSTREAM_EXAMPLE_CONFIG="${PROJECT_SOURCE_DIR}/systemd/knotstreamd.toml")
