# knotstream-sim: the device emulator. The device model (commands, frames, fault scheduling) is a
# pure library the tests drive directly; pty_server is its pseudo-terminal shell; main.cpp the CLI.
add_library(knotstream_sim_core
  src/device_model.cpp
  src/pty_server.cpp
)
add_library(knotstream::sim_core ALIAS knotstream_sim_core)
target_include_directories(knotstream_sim_core PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(knotstream_sim_core PUBLIC knotstream::packets)
knotstream_target_defaults(knotstream_sim_core)

add_executable(knotstream-sim src/main.cpp)
knotstream_target_defaults(knotstream-sim)
target_compile_definitions(knotstream-sim PRIVATE
  KNOTSTREAM_SIM_DEFAULT_RECORDING="${CMAKE_CURRENT_SOURCE_DIR}/data/Capture0002.c3d")
target_link_libraries(knotstream-sim PRIVATE knotstream::sim_core knotstream::drivers CLI11::CLI11)
install(TARGETS knotstream-sim RUNTIME DESTINATION bin)
