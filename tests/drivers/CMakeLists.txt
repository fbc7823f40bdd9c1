knotstream_add_test(packets_tests
  SOURCES packets/wire_test.cpp packets/decoder_test.cpp
  LIBS knotstream::packets)

# The drivers are tested against the emulator's device model (a fake link around it) and the
# emulator's pty shell, so this binary links knotstream::sim_pty (and so the device model) as a
# test peer; the replay of knotstream recordings makes its .ksr files with the pure session
# pipeline (as `knotstream compress` does) and checks them with the session's sample decoder.
knotstream_add_test(drivers_tests
  SOURCES replay_test.cpp replay_ksr_test.cpp fake_link_test.cpp serial_pty_test.cpp source_spec_test.cpp
  LIBS knotstream::drivers knotstream::sim_pty knotstream::formats knotstream::session
       knotstream::codec knotstream::codec_reference knotstream::protocol
  PROPERTIES TIMEOUT 120)

# The whole trial on real data (#18 items 1, 2 and 20): every corpus and c3d.org C3D with analog
# channels or model outputs through compress_to_recording, decode_knotstream_recording, write_c3d
# and read_c3d (the way `compress` and `decode` to .c3d take it).
knotstream_add_test(trial_roundtrip_tests
  SOURCES trial_roundtrip_test.cpp ${PROJECT_SOURCE_DIR}/tests/formats/test_files.cpp
  LIBS knotstream::drivers knotstream::formats knotstream::session knotstream::protocol
  PROPERTIES TIMEOUT 300)
target_include_directories(trial_roundtrip_tests PRIVATE ${PROJECT_SOURCE_DIR}/tests/formats)

# The real libusb code against an emulated device (umockdev): its own binary, run under
# umockdev-wrapper (LD_PRELOAD), so it is registered with a plain add_test.
pkg_check_modules(UMOCKDEV IMPORTED_TARGET umockdev-1.0)
find_program(UMOCKDEV_WRAPPER umockdev-wrapper)
if(UMOCKDEV_FOUND AND UMOCKDEV_WRAPPER)
  add_executable(usb_umockdev_tests usb_umockdev_test.cpp)
  knotstream_target_defaults(usb_umockdev_tests)
  target_link_libraries(usb_umockdev_tests PRIVATE knotstream::drivers knotstream::sim_device knotstream::formats
                        knotstream::test_support PkgConfig::UMOCKDEV GTest::gtest GTest::gtest_main)
  add_test(NAME drivers.usb_umockdev COMMAND ${UMOCKDEV_WRAPPER} $<TARGET_FILE:usb_umockdev_tests>)
  # The preload library comes before the sanitizer runtime in the asan preset.
  set_tests_properties(drivers.usb_umockdev PROPERTIES TIMEOUT 60
    ENVIRONMENT "KNOTSTREAM_CORPUS_DIR=${KNOTSTREAM_CORPUS_DIR};ASAN_OPTIONS=verify_asan_link_order=0:detect_leaks=0")
else()
  message(STATUS "umockdev not found: the USB umockdev test is not built")
endif()

# Every public header of packets, drivers and sim compiles on its own (one generated .cpp each).
file(GLOB _ks_headers CONFIGURE_DEPENDS
  ${PROJECT_SOURCE_DIR}/drivers/packets/include/knotstream/packets/*.hpp
  ${PROJECT_SOURCE_DIR}/drivers/include/knotstream/drivers/*.hpp
  ${PROJECT_SOURCE_DIR}/sim/include/knotstream/sim/*.hpp
  ${PROJECT_SOURCE_DIR}/sim/device/include/knotstream/sim/*.hpp)
set(_ks_header_sources)
foreach(_h ${_ks_headers})
  get_filename_component(_n ${_h} NAME_WE)
  set(_f ${CMAKE_CURRENT_BINARY_DIR}/header_check/${_n}.cpp)
  file(CONFIGURE OUTPUT ${_f} CONTENT "#include \"${_h}\"\n")
  list(APPEND _ks_header_sources ${_f})
endforeach()
add_library(drivers_header_check OBJECT ${_ks_header_sources})
target_link_libraries(drivers_header_check PRIVATE knotstream::drivers knotstream::sim_pty)
knotstream_target_defaults(drivers_header_check)
