#pragma once
/// \file
/// How a `knotstream` sub-command joins the tool: each file in tools/commands/ defines a setup
/// function that adds its CLI11 sub-command, and registers it with KNOTSTREAM_REGISTER_COMMAND.
/// A command reports failure by throwing knotstream::tools::command_error (message, exit status
/// from knotstream/core/exit_code.hpp); main prints "knotstream: error: <message>" and exits with
/// that status.

#include <CLI/CLI.hpp>

#include <filesystem>
#include <stdexcept>
#include <string>
#include <vector>

#include "knotstream/core/exit_code.hpp"
#include "knotstream/core/trajectory.hpp"

namespace knotstream::tools {

using command_setup = void (*)(CLI::App& app);

/// A command's failure, with the process exit status (exit_code::failure by default).
class command_error : public std::runtime_error {
 public:
  explicit command_error(const std::string& message, ::knotstream::exit_code code = ::knotstream::exit_code::failure)
      : std::runtime_error(message), exit_code_(to_int(code)) {}
  [[nodiscard]] int exit_code() const noexcept { return exit_code_; }

 private:
  int exit_code_;
};

/// Throws command_error(no_input) unless `path` names a file this process can open for reading:
/// every command checks its inputs this way, so a missing file is the same status everywhere.
void require_input_file(const std::filesystem::path& path);

/// Reads a C3D, TRC or CSV input: require_input_file, then the reader. Throws command_error: usage for
/// an extension no reader takes, damaged_input for a file its reader refuses. The reader's
/// warnings (a file cut short, say) are in the result: print them with print_reader_warnings.
trajectory load_input(const std::filesystem::path& path);

/// Prints what a reader noticed but read past ("knotstream: warning: FILE: ...") on stderr.
void print_reader_warnings(const std::filesystem::path& path, const std::vector<std::string>& warnings);

/// Writes a trajectory as C3D, TRC or CSV (by extension). A C3D numbers frames from 1: a
/// trajectory numbered from 0 (a live session's device frames) is written from frame 1. A C3D
/// keeps everything (model outputs, analog data, parameters); TRC writes the markers alone and
/// TRC and CSV no analog data, each saying on stderr what it leaves out.
/// Throws command_error.
void save_output(trajectory t, const std::filesystem::path& path);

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
