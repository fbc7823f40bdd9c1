# knotstream::formats — C3D, TRC and CSV over byte buffers (pure), plus the thin file helper
# (load.cpp) that reads and writes whole files by extension.
add_library(knotstream_formats
  src/c3d_reader.cpp
  src/c3d_writer.cpp
  src/c3d_common.cpp
  src/trc.cpp
  src/csv.cpp
  src/units.cpp
  src/load.cpp
)
add_library(knotstream::formats ALIAS knotstream_formats)
target_include_directories(knotstream_formats
  PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(knotstream_formats PUBLIC knotstream::core)
knotstream_target_defaults(knotstream_formats)
