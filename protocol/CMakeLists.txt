# knotstream::protocol — the wire protocol and recording format (docs/protocol.md). Pure: no
# sockets, threads, clocks or files; encoders append to caller buffers, decoders take bytes.
# The handshake's HMAC (src/auth.cpp) is OpenSSL's libcrypto: one implementation for daemon and client.
find_package(OpenSSL REQUIRED)

add_library(knotstream_protocol
  src/analog_coding.cpp
  src/auth.cpp
  src/body_parser.cpp
  src/channel_pattern.cpp
  src/compact.cpp
  src/crc32c.cpp
  src/encoder.cpp
  src/handshake.cpp
  src/records.cpp
  src/recording.cpp
  src/session_validator.cpp
  src/record_decoder.cpp
  src/zstd_frame.cpp
)
add_library(knotstream::protocol ALIAS knotstream_protocol)
target_include_directories(knotstream_protocol PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
# libzstd compresses a version 2 recording's label list (docs/protocol.md §9.4), PARAMETERS and
# ANALOG (§4.21, §4.23).
target_link_libraries(knotstream_protocol PUBLIC knotstream::core PRIVATE OpenSSL::Crypto PkgConfig::ZSTD)
target_compile_features(knotstream_protocol PUBLIC cxx_std_20)
set_target_properties(knotstream_protocol PROPERTIES EXPORT_NAME protocol)
knotstream_target_defaults(knotstream_protocol)
