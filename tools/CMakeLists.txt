# knotstream — the command-line tool. Every sub-command is one file in commands/ that registers
# itself (command.hpp); the folder is globbed so that adding a command touches only its own file.
file(GLOB _commands CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/commands/*.cpp)
add_executable(knotstream main.cpp recording_io.cpp client_session.cpp ${_commands})
knotstream_target_defaults(knotstream)
target_include_directories(knotstream PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(knotstream PRIVATE KNOTSTREAM_VERSION="${PROJECT_VERSION}")
target_link_libraries(knotstream PRIVATE
  knotstream::formats knotstream::codec knotstream::codec_reference knotstream::protocol
  knotstream::session knotstream::client CLI11::CLI11 nlohmann_json::nlohmann_json fmt::fmt)
if(KNOTSTREAM_INSTALL)
  install(TARGETS knotstream RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
endif()
