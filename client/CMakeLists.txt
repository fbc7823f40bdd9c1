# knotstream::client — the Asio client of a knotstream server (handshake, subscribe, resume with
# backoff, heartbeats) and recording files on disk. The shell around knotstream::protocol; part of
# the CMake package (top-level CMakeLists.txt, KNOTSTREAM_INSTALL).
find_package(OpenSSL REQUIRED)
find_package(Threads REQUIRED)

add_library(knotstream_client
  src/auth.cpp
  src/byte_sink.cpp
  src/connection.cpp
  src/recorder_stop.cpp
  src/recording_file.cpp
)
add_library(knotstream::client ALIAS knotstream_client)
target_include_directories(knotstream_client PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(knotstream_client
  PUBLIC knotstream::protocol Boost::headers Threads::Threads
  PRIVATE OpenSSL::Crypto)  # RAND_bytes for nonces; the proofs are knotstream::protocol's
target_compile_features(knotstream_client PUBLIC cxx_std_20)
set_target_properties(knotstream_client PROPERTIES EXPORT_NAME client)
knotstream_target_defaults(knotstream_client)
