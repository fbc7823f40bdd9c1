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
  src/retention_log.cpp
)
add_library(knotstream::daemon ALIAS knotstream_daemon)
target_include_directories(knotstream_daemon PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(knotstream_daemon PUBLIC knotstream::core knotstream::session knotstream::protocol
                      PRIVATE PkgConfig::TOMLPP)
knotstream_target_defaults(knotstream_daemon)

add_library(knotstream_daemon_shell
  src/auth.cpp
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
  # Relative destinations are under CMAKE_INSTALL_PREFIX. systemd, udev and sysusers read
  # <prefix>/lib/... (not the multiarch libdir); a package for the root file system passes e.g.
  # -DKNOTSTREAM_SYSTEMD_UNIT_DIR=$(pkg-config --variable=systemdsystemunitdir systemd).
  set(KNOTSTREAM_SYSTEMD_UNIT_DIR "lib/systemd/system" CACHE PATH
      "Where knotstreamd.service is installed (relative: under CMAKE_INSTALL_PREFIX)")
  set(KNOTSTREAM_UDEV_RULES_DIR "lib/udev/rules.d" CACHE PATH
      "Where 99-knotstream.rules is installed (relative: under CMAKE_INSTALL_PREFIX)")
  set(KNOTSTREAM_SYSUSERS_DIR "lib/sysusers.d" CACHE PATH
      "Where knotstream.conf (sysusers.d) is installed (relative: under CMAKE_INSTALL_PREFIX)")
  set(_ks_unit_dir "${KNOTSTREAM_SYSTEMD_UNIT_DIR}")
  if(NOT _ks_unit_dir)  # a build directory configured before the default was a path
    set(_ks_unit_dir "lib/systemd/system")
  endif()
  install(TARGETS knotstreamd RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})  # the unit runs /usr/bin/knotstreamd
  install(FILES ${PROJECT_SOURCE_DIR}/systemd/knotstreamd.service DESTINATION ${_ks_unit_dir})
  install(FILES ${PROJECT_SOURCE_DIR}/systemd/99-knotstream.rules DESTINATION ${KNOTSTREAM_UDEV_RULES_DIR})
  install(FILES ${PROJECT_SOURCE_DIR}/systemd/knotstream.sysusers DESTINATION ${KNOTSTREAM_SYSUSERS_DIR}
          RENAME knotstream.conf)
  install(FILES ${PROJECT_SOURCE_DIR}/systemd/knotstreamd.toml DESTINATION ${CMAKE_INSTALL_SYSCONFDIR}/knotstream)
endif()
