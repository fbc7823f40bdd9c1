# knotstreamd — the capture-side daemon.
#   knotstream_daemon: configuration (and, as it lands, the pipeline and the Asio server)
add_library(knotstream_daemon
  src/config.cpp
  src/delivery.cpp
  src/retention_log.cpp
)
add_library(knotstream::daemon ALIAS knotstream_daemon)
target_include_directories(knotstream_daemon PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(knotstream_daemon PUBLIC knotstream::core PRIVATE PkgConfig::TOMLPP)
knotstream_target_defaults(knotstream_daemon)
