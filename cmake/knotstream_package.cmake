# CMake package export of the libraries other teams link: knotstream::core, knotstream::protocol
# and knotstream::client, installed with their headers and a knotstreamConfig.cmake so that
#   find_package(knotstream 0.1 REQUIRED)  +  target_link_libraries(app PRIVATE knotstream::client)
# works against an install prefix. Everything here is in the install component "knotstream_dev",
# so `cmake --install <build> --component knotstream_dev` stages just these files.
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

set(_ks_cmake_dir ${CMAKE_INSTALL_LIBDIR}/cmake/knotstream)

set_target_properties(knotstream_core PROPERTIES EXPORT_NAME core)
install(TARGETS knotstream_core knotstream_protocol knotstream_client
        EXPORT knotstreamTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} COMPONENT knotstream_dev
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR} COMPONENT knotstream_dev
        INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
foreach(_ks_module core protocol client)
  install(DIRECTORY ${PROJECT_SOURCE_DIR}/${_ks_module}/include/
          DESTINATION ${CMAKE_INSTALL_INCLUDEDIR} COMPONENT knotstream_dev)
endforeach()
install(EXPORT knotstreamTargets NAMESPACE knotstream:: DESTINATION ${_ks_cmake_dir}
        COMPONENT knotstream_dev)

file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/knotstreamConfig.cmake.in [=[
@PACKAGE_INIT@
# knotstream: knotstream::core, knotstream::protocol (pure wire format and recording files) and
# knotstream::client (Boost.Asio client; needs Boost 1.81 headers and OpenSSL).
include(CMakeFindDependencyMacro)
find_dependency(Threads)
find_dependency(Boost 1.81 CONFIG)
find_dependency(OpenSSL)
include("${CMAKE_CURRENT_LIST_DIR}/knotstreamTargets.cmake")
check_required_components(knotstream)
]=])
configure_package_config_file(${CMAKE_CURRENT_BINARY_DIR}/knotstreamConfig.cmake.in
                              ${CMAKE_CURRENT_BINARY_DIR}/knotstreamConfig.cmake
                              INSTALL_DESTINATION ${_ks_cmake_dir})
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/knotstreamConfigVersion.cmake
                                 VERSION ${PROJECT_VERSION} COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/knotstreamConfig.cmake
              ${CMAKE_CURRENT_BINARY_DIR}/knotstreamConfigVersion.cmake
        DESTINATION ${_ks_cmake_dir} COMPONENT knotstream_dev)
