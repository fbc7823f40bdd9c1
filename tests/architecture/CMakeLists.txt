# The functional core stays pure: this code may not include Asio/Boost, spdlog, libusb or systemd,
# nor a knotstream header that does (the check follows knotstream/... includes).
#   folders: core, codec (the streaming codec and codec/reference), protocol, formats, session (the
#            pipeline and the sample decoder), drivers/packets (device packets), sim/device (the
#            emulator's device model)
#   targets in mixed folders: knotstream_daemon, the daemon's pure library (its source list, so a
#            file added to it is checked without touching this list)
set(_pure_folders core codec protocol formats session drivers/packets sim/device)
set(_pure_targets knotstream_daemon)

set(_pure_files "")
foreach(_target IN LISTS _pure_targets)
  get_target_property(_dir ${_target} SOURCE_DIR)
  get_target_property(_sources ${_target} SOURCES)
  foreach(_src IN LISTS _sources)
    if(NOT IS_ABSOLUTE "${_src}")
      set(_src "${_dir}/${_src}")
    endif()
    list(APPEND _pure_files "${_src}")
  endforeach()
endforeach()
file(GLOB _include_roots LIST_DIRECTORIES true
     ${PROJECT_SOURCE_DIR}/*/include ${PROJECT_SOURCE_DIR}/*/*/include)

add_test(NAME architecture.pure_folders_have_no_shell_includes
         COMMAND ${CMAKE_COMMAND} -DROOT=${PROJECT_SOURCE_DIR} "-DFOLDERS=${_pure_folders}"
                 "-DINCLUDE_ROOTS=${_include_roots}"
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/check_pure_includes.cmake)
add_test(NAME architecture.pure_daemon_library_has_no_shell_includes
         COMMAND ${CMAKE_COMMAND} -DROOT=${PROJECT_SOURCE_DIR} "-DFILES=${_pure_files}"
                 "-DINCLUDE_ROOTS=${_include_roots}"
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/check_pure_includes.cmake)
# The check itself must be able to fail: on a fixture that includes spdlog, and on a pure-looking
# file that reaches spdlog only through a knotstream header it includes.
add_test(NAME architecture.check_rejects_an_impure_header
         COMMAND ${CMAKE_COMMAND} -DROOT=${CMAKE_CURRENT_SOURCE_DIR} -DFOLDERS=bad_fixture
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/check_pure_includes.cmake)
add_test(NAME architecture.check_follows_knotstream_includes
         COMMAND ${CMAKE_COMMAND} -DROOT=${CMAKE_CURRENT_SOURCE_DIR} -DFILES=bad_transitive/pure.cpp
                 -DINCLUDE_ROOTS=${CMAKE_CURRENT_SOURCE_DIR}/bad_transitive/include
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/check_pure_includes.cmake)
# Each must fail for the reason it is there (the violation named), not for any error.
set_tests_properties(architecture.check_rejects_an_impure_header PROPERTIES
  PASS_REGULAR_EXPRESSION "must not include shell dependencies:.*leaky.hpp: #include <spdlog/spdlog.h>")
set_tests_properties(architecture.check_follows_knotstream_includes PROPERTIES
  PASS_REGULAR_EXPRESSION "must not include shell dependencies:.*logging.hpp: #include <spdlog/spdlog.h>")
