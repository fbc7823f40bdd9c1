# knotstream::packets — the pure device-packet layer (docs/device.md): bytes in, frames out.
# Standard library and core only (tests/architecture enforces it).
add_library(knotstream_packets
  packets/src/wire.cpp
  packets/src/messages.cpp
  packets/src/packet_decoder.cpp
  packets/src/frame_decoder.cpp
  packets/src/link_budget.cpp
)
add_library(knotstream::packets ALIAS knotstream_packets)
target_include_directories(knotstream_packets PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/packets/include>)
target_link_libraries(knotstream_packets PUBLIC knotstream::core)
knotstream_target_defaults(knotstream_packets)

# knotstream::drivers — the frame sources the daemon consumes: device_source over a byte_link
# (serial tty, USB bulk), and the replay source (C3D, TRC, and knotstream recordings decoded
# by knotstream::session's sample decoder). Shell code: threads, descriptors, libusb.
find_package(Threads REQUIRED)
add_library(knotstream_drivers
  src/device_source.cpp
  src/serial_link.cpp
  src/serial_baud.cpp
  src/usb_link.cpp
  src/replay_source.cpp
  src/replay_file.cpp
  src/source_spec.cpp
)
add_library(knotstream::drivers ALIAS knotstream_drivers)
target_include_directories(knotstream_drivers PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(knotstream_drivers
  PUBLIC knotstream::packets knotstream::core
  PRIVATE knotstream::formats knotstream::protocol knotstream::session PkgConfig::LIBUSB Threads::Threads)
knotstream_target_defaults(knotstream_drivers)
