# knotstream-sim: the device emulator, in three layers (as drivers/ has packets/ under its shells):
#   knotstream::sim_device  device/: the device model (commands, frames, seeded fault scheduling),
#                           a pure library the tests drive directly: bytes and device time in,
#                           bytes out. No pty, threads or clocks (tests/architecture checks it).
#   knotstream::sim_pty     the pseudo-terminal shell: a pty, the steady clock pacing frames,
#                           stalls and unplugs carried out.
#   knotstream-sim          main.cpp: the command line.
add_library(knotstream_sim_device device/src/device_model.cpp)
add_library(knotstream::sim_device ALIAS knotstream_sim_device)
target_include_directories(knotstream_sim_device PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/device/include>)
target_link_libraries(knotstream_sim_device PUBLIC knotstream::packets knotstream::core)
knotstream_target_defaults(knotstream_sim_device)

add_library(knotstream_sim_pty src/pty_server.cpp)
add_library(knotstream::sim_pty ALIAS knotstream_sim_pty)
target_include_directories(knotstream_sim_pty PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(knotstream_sim_pty PUBLIC knotstream::sim_device)
knotstream_target_defaults(knotstream_sim_pty)

add_executable(knotstream-sim src/main.cpp)
knotstream_target_defaults(knotstream-sim)
target_compile_definitions(knotstream-sim PRIVATE
  KNOTSTREAM_SIM_DEFAULT_RECORDING="${CMAKE_CURRENT_SOURCE_DIR}/data/Capture0002.c3d"
  KNOTSTREAM_VERSION="${PROJECT_VERSION}")
target_link_libraries(knotstream-sim PRIVATE knotstream::sim_pty knotstream::drivers CLI11::CLI11)
if(KNOTSTREAM_INSTALL)
  install(TARGETS knotstream-sim RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
endif()
