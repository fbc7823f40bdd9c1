# knotstream::core — vocabulary types (trajectory, vec3, result). Standard library only.
add_library(knotstream_core
  src/channel.cpp
  src/trajectory.cpp
  src/units.cpp
)
add_library(knotstream::core ALIAS knotstream_core)
target_include_directories(knotstream_core PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_compile_features(knotstream_core PUBLIC cxx_std_20)
set_target_properties(knotstream_core PROPERTIES EXPORT_NAME core)
knotstream_target_defaults(knotstream_core)
