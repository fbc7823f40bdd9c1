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
  src/glob.cpp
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

add_executable(knotstreamd src/main.cpp)
target_link_libraries(knotstreamd PRIVATE knotstream::daemon_shell CLI11::CLI11)
knotstream_target_defaults(knotstreamd)

include(GNUInstallDirs)
install(TARGETS knotstreamd RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})  # the unit runs /usr/bin/knotstreamd
# The unit goes where systemd looks for packaged units (pkg-config systemd, else the usual path).
set(KNOTSTREAM_SYSTEMD_UNIT_DIR "" CACHE PATH "Where to install knotstreamd.service (default: from pkg-config systemd)")
if(NOT KNOTSTREAM_SYSTEMD_UNIT_DIR)
  pkg_get_variable(_unitdir systemd systemdsystemunitdir)
  if(NOT _unitdir)
    set(_unitdir "${CMAKE_INSTALL_PREFIX}/lib/systemd/system")
  endif()
  set(KNOTSTREAM_SYSTEMD_UNIT_DIR "${_unitdir}")
endif()
install(FILES ${PROJECT_SOURCE_DIR}/systemd/knotstreamd.service DESTINATION ${KNOTSTREAM_SYSTEMD_UNIT_DIR})
install(FILES ${PROJECT_SOURCE_DIR}/systemd/99-knotstream.rules DESTINATION ${CMAKE_INSTALL_PREFIX}/lib/udev/rules.d)
install(FILES ${PROJECT_SOURCE_DIR}/systemd/knotstream.sysusers DESTINATION ${CMAKE_INSTALL_PREFIX}/lib/sysusers.d
        RENAME knotstream.conf)
install(FILES ${PROJECT_SOURCE_DIR}/systemd/knotstreamd.toml DESTINATION ${CMAKE_INSTALL_SYSCONFDIR}/knotstream)
