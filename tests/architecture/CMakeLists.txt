# The functional core stays pure: these folders may not include Asio/Boost, spdlog, libusb or
# systemd. drivers/packets is the pure device-packet layer inside drivers/; session is the
# session pipeline the daemon and `knotstream compress` share.
set(_pure core codec protocol formats session drivers/packets)
add_test(NAME architecture.pure_folders_have_no_shell_includes
         COMMAND ${CMAKE_COMMAND} -DROOT=${PROJECT_SOURCE_DIR} "-DFOLDERS=${_pure}"
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/check_pure_includes.cmake)
# The check itself must be able to fail: run it on a fixture that includes spdlog.
add_test(NAME architecture.check_rejects_an_impure_header
         COMMAND ${CMAKE_COMMAND} -DROOT=${CMAKE_CURRENT_SOURCE_DIR} -DFOLDERS=bad_fixture
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/check_pure_includes.cmake)
set_tests_properties(architecture.check_rejects_an_impure_header PROPERTIES WILL_FAIL TRUE)
