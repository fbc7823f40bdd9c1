cmake_minimum_required(VERSION 3.25)
project(knotstream VERSION 0.1.0 LANGUAGES CXX
        DESCRIPTION "Live asynchronous spline compression of motion-capture marker streams")

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

# Options default on only when knotstream is the top-level project (as spdlog and fmt do).
set(_ks_top OFF)
if(PROJECT_IS_TOP_LEVEL)
  set(_ks_top ON)
endif()
option(KNOTSTREAM_BUILD_TESTS "Build the test suite" ${_ks_top})
option(KNOTSTREAM_BUILD_BENCH "Build the Google Benchmark programs" ${_ks_top})
option(KNOTSTREAM_BUILD_FUZZ "Build libFuzzer targets (clang) or corpus replayers (other compilers)" ${_ks_top})
option(KNOTSTREAM_INSTALL "Install the programs, the systemd files and the CMake package" ${_ks_top})
option(KNOTSTREAM_WERROR "Treat warnings as errors" OFF)
set(KNOTSTREAM_CORPUS_DIR "${PROJECT_SOURCE_DIR}/../shared/data/mocap"
    CACHE PATH "Folder of real recordings the tests and benchmarks read")

include(GNUInstallDirs)
include(cmake/knotstream_warnings.cmake)

# Dependencies: Debian packages only, found here once for every folder.
find_package(Boost 1.81 REQUIRED CONFIG)
find_package(fmt REQUIRED)
find_package(spdlog REQUIRED)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(LIBUSB REQUIRED IMPORTED_TARGET libusb-1.0)
pkg_check_modules(TOMLPP REQUIRED IMPORTED_TARGET tomlplusplus)
pkg_check_modules(ZSTD REQUIRED IMPORTED_TARGET libzstd)

if(KNOTSTREAM_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  # Only the codec tests' independent reference solve (tests/codec/reference_greedy.hpp) uses it.
  find_package(Eigen3 3.4 REQUIRED NO_MODULE)
endif()
if(KNOTSTREAM_BUILD_BENCH)
  find_package(benchmark REQUIRED)
endif()

# Pure libraries (no sockets, threads, clocks, files-as-I/O or logging), innermost first.
add_subdirectory(core)
add_subdirectory(formats)
add_subdirectory(codec)
add_subdirectory(protocol)
add_subdirectory(session)
# Shells: Asio, threads, descriptors, libusb, logging.
add_subdirectory(client)
add_subdirectory(drivers)
add_subdirectory(sim)
add_subdirectory(daemon)
add_subdirectory(tools)

if(KNOTSTREAM_BUILD_TESTS)
  add_subdirectory(tests)
endif()
if(KNOTSTREAM_BUILD_BENCH)
  add_subdirectory(bench)
endif()
if(KNOTSTREAM_BUILD_FUZZ)
  add_subdirectory(fuzz)
endif()

# The CMake package other teams link (spdlog's layout): knotstream::core, knotstream::codec,
# knotstream::protocol, knotstream::session (the sample decoder: records to marker positions) and
# knotstream::client with their headers, in the install component "knotstream_dev":
#   find_package(knotstream 0.1 REQUIRED)
#   target_link_libraries(app PRIVATE knotstream::client knotstream::session)
# against an install prefix (`cmake --install <build> --component knotstream_dev`), or against
# this build tree (knotstream_DIR=<build>). tests/consumer builds a project both ways.
if(KNOTSTREAM_INSTALL)
  include(CMakePackageConfigHelpers)
  set(_ks_cmake_dir ${CMAKE_INSTALL_LIBDIR}/cmake/knotstream)
  install(TARGETS knotstream_core knotstream_codec knotstream_protocol knotstream_session knotstream_client
          EXPORT knotstreamTargets
          ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} COMPONENT knotstream_dev
          LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR} COMPONENT knotstream_dev)
  install(DIRECTORY core/include/ codec/include/ protocol/include/ session/include/ client/include/
          DESTINATION ${CMAKE_INSTALL_INCLUDEDIR} COMPONENT knotstream_dev)
  install(EXPORT knotstreamTargets NAMESPACE knotstream:: DESTINATION ${_ks_cmake_dir}
          COMPONENT knotstream_dev)
  export(EXPORT knotstreamTargets NAMESPACE knotstream:: FILE ${PROJECT_BINARY_DIR}/knotstreamTargets.cmake)
  configure_package_config_file(cmake/knotstreamConfig.cmake.in ${PROJECT_BINARY_DIR}/knotstreamConfig.cmake
                                INSTALL_DESTINATION ${_ks_cmake_dir})
  write_basic_package_version_file(${PROJECT_BINARY_DIR}/knotstreamConfigVersion.cmake
                                   VERSION ${PROJECT_VERSION} COMPATIBILITY SameMinorVersion)
  install(FILES ${PROJECT_BINARY_DIR}/knotstreamConfig.cmake ${PROJECT_BINARY_DIR}/knotstreamConfigVersion.cmake
          DESTINATION ${_ks_cmake_dir} COMPONENT knotstream_dev)
endif()
