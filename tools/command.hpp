#pragma once
/// \file
/// How a `knotstream` sub-command joins the tool: each file in tools/commands/ defines a setup
/// function that adds its CLI11 sub-command, and registers it with KNOTSTREAM_REGISTER_COMMAND.
/// A command reports failure by throwing knotstream::tools::command_error (message, exit code);
/// main prints "knotstream: error: <message>" and exits with that code.

#include <CLI/CLI.hpp>

#include <stdexcept>
#include <string>
#include <vector>

namespace knotstream::tools {

using command_setup = void (*)(CLI::App& app);

/// A command's failure, with the process exit code (1 by default).
class command_error : public std::runtime_error {
 public:
  explicit command_error(const std::string& message, int exit_code = 1)
      : std::runtime_error(message), exit_code_(exit_code) {}
  [[nodiscard]] int exit_code() const noexcept { return exit_code_; }

 private:
  int exit_code_;
};

/// The registered commands, in registration order (main sorts them by name).
std::vector<std::pair<const char*, command_setup>>& registered_commands();

struct command_registration {
  command_registration(const char* name, command_setup setup) {
    registered_commands().emplace_back(name, setup);
  }
};

}  // namespace knotstream::tools

#define KNOTSTREAM_REGISTER_COMMAND(name, setup) \
  static const ::knotstream::tools::command_registration knotstream_command_##setup{name, setup}
