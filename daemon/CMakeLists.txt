# knotstreamd — the capture-side daemon.
#   knotstream_daemon         the pure core: configuration (one key table), retention log,
#                             per-client delivery policy, the client-protocol state machine, globs.
#                             No sockets, threads, clocks, files-as-I/O or logging.
#                             (The session pipeline, frames -> numbered records, is knotstream::session.)
#   knotstream_daemon_shell   the imperative shell: the Asio server (server, source_bridge,
#                             session_state, connection, connection_manager, metrics_http, and the
#                             counter table they render), spool files, the drivers' frame sources,
#                             random nonces (OpenSSL), systemd notification.
#   knotstreamd               main: config file + flags, logging, signals, watchdog.
find_package(OpenSSL REQUIRED)
find_package(Threads REQUIRED)

add_library(knotstream_daemon
  src/client_protocol.cpp
  src/config.cpp
  src/delivery.cpp
  src/peer_address.cpp
  src/retention_log.cpp
)
add_library(knotstream::daemon ALIAS knotstream_daemon)
target_include_directories(knotstream_daemon PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(knotstream_daemon PUBLIC knotstream::core knotstream::session knotstream::protocol
                      PRIVATE PkgConfig::TOMLPP)
knotstream_target_defaults(knotstream_daemon)

add_library(knotstream_daemon_shell
  src/auth.cpp
  src/config_files.cpp
  src/connection.cpp
  src/connection_manager.cpp
  src/counters.cpp
  src/metrics_http.cpp
  src/net.cpp
  src/notify.cpp
  src/server.cpp
  src/session_state.cpp
  src/source_bridge.cpp
  src/sources.cpp
  src/spool.cpp
  src/tcp_progress.cpp
)
add_library(knotstream::daemon_shell ALIAS knotstream_daemon_shell)
target_link_libraries(knotstream_daemon_shell
  PUBLIC knotstream::daemon knotstream::drivers Boost::headers spdlog::spdlog Threads::Threads
  PRIVATE OpenSSL::Crypto)
knotstream_target_defaults(knotstream_daemon_shell)
# GCC 12 (Debian 12) at -O1 (the asan preset) inlines Boost.Asio's awaitable frame allocator
# (aligned_alloc in operator new, free via operator delete) and reports the matched pair as
# mismatched: a known false positive (GCC PR 109224), not a bug in our code.
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 14)
  target_compile_options(knotstream_daemon_shell PRIVATE -Wno-mismatched-new-delete)
endif()

add_executable(knotstreamd src/main.cpp)
target_link_libraries(knotstreamd PRIVATE knotstream::daemon_shell CLI11::CLI11)
# The one version: the project's, as `knotstream --version` prints it.
target_compile_definitions(knotstreamd PRIVATE KNOTSTREAM_VERSION="${PROJECT_VERSION}")
knotstream_target_defaults(knotstreamd)

if(KNOTSTREAM_INSTALL)
  # Every destination is relative to the install's prefix unless set absolute on purpose, so
  # `cmake --install <build> --prefix P` writes only under P (package.install_prefix checks it).
  # systemd, udev and sysusers read <prefix>/lib/... (not the multiarch libdir); a package for the
  # root file system passes e.g. -DKNOTSTREAM_SYSTEMD_UNIT_DIR=/usr/lib/systemd/system.
  # STRING, not PATH: CMake makes a relative PATH given with -D absolute against the working directory.
  set(KNOTSTREAM_SYSTEMD_UNIT_DIR "lib/systemd/system" CACHE STRING
      "Where knotstreamd.service is installed (relative: under the install prefix)")
  set(KNOTSTREAM_UDEV_RULES_DIR "lib/udev/rules.d" CACHE STRING
      "Where 99-knotstream.rules is installed (relative: under the install prefix)")
  set(KNOTSTREAM_SYSUSERS_DIR "lib/sysusers.d" CACHE STRING
      "Where knotstream.conf (sysusers.d) is installed (relative: under the install prefix)")
  # An empty value (a build directory configured when the default was empty) is the default.
  foreach(_ks_pair "KNOTSTREAM_SYSTEMD_UNIT_DIR=lib/systemd/system" "KNOTSTREAM_UDEV_RULES_DIR=lib/udev/rules.d"
                   "KNOTSTREAM_SYSUSERS_DIR=lib/sysusers.d")
    string(REPLACE "=" ";" _ks_pair "${_ks_pair}")
    list(GET _ks_pair 0 _ks_var)
    list(GET _ks_pair 1 _ks_default)
    if("${${_ks_var}}" STREQUAL "")
      set(${_ks_var} "${_ks_default}")
    endif()
  endforeach()
  install(TARGETS knotstreamd RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
  # The unit is made at install time (cmake/knotstream_install_unit.cmake): its ExecStart, --config
  # and Documentation are the paths this install writes, under the prefix it is given.
  set(_ks_unit ${CMAKE_CURRENT_BINARY_DIR}/install/knotstreamd.service)
  install(CODE "set(KNOTSTREAM_UNIT_IN \"${PROJECT_SOURCE_DIR}/systemd/knotstreamd.service.in\")
    set(KNOTSTREAM_UNIT_OUT \"${_ks_unit}\")
    set(KNOTSTREAM_BINDIR \"${CMAKE_INSTALL_BINDIR}\")
    set(KNOTSTREAM_SYSCONFDIR \"${CMAKE_INSTALL_SYSCONFDIR}\")
    set(KNOTSTREAM_DOCDIR \"${CMAKE_INSTALL_DOCDIR}\")")
  install(SCRIPT ${PROJECT_SOURCE_DIR}/cmake/knotstream_install_unit.cmake)
  install(FILES ${_ks_unit} DESTINATION ${KNOTSTREAM_SYSTEMD_UNIT_DIR})
  install(FILES ${PROJECT_SOURCE_DIR}/systemd/99-knotstream.rules DESTINATION ${KNOTSTREAM_UDEV_RULES_DIR})
  install(FILES ${PROJECT_SOURCE_DIR}/systemd/knotstream.sysusers DESTINATION ${KNOTSTREAM_SYSUSERS_DIR}
          RENAME knotstream.conf)
  install(FILES ${PROJECT_SOURCE_DIR}/systemd/knotstreamd.toml DESTINATION ${CMAKE_INSTALL_SYSCONFDIR}/knotstream)
  # The unit's Documentation= (and the protocol the client library speaks).
  install(FILES ${PROJECT_SOURCE_DIR}/docs/operations.md ${PROJECT_SOURCE_DIR}/docs/protocol.md
          DESTINATION ${CMAKE_INSTALL_DOCDIR})
endif()
