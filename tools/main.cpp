// knotstream: the command-line tool. Each sub-command lives in tools/commands/.
#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <cstdio>
#include <fstream>
#include <string_view>

#include "command.hpp"
#include "knotstream/formats/load.hpp"

namespace knotstream::tools {

std::vector<std::pair<const char*, command_setup>>& registered_commands() {
  static std::vector<std::pair<const char*, command_setup>> commands;
  return commands;
}

void require_input_file(const std::filesystem::path& path) {
  std::error_code ec;
  const auto status = std::filesystem::status(path, ec);
  if (!std::filesystem::exists(status)) throw command_error(path.string() + ": no such file", exit_code::no_input);
  if (std::filesystem::is_directory(status)) {
    throw command_error(path.string() + ": is a directory, not a file", exit_code::no_input);
  }
  if (!std::ifstream(path, std::ios::binary)) throw command_error(path.string() + ": cannot open", exit_code::no_input);
}

namespace {
std::string lower_extension(const std::filesystem::path& path) {
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return char(std::tolower(c)); });
  return ext;
}
}  // namespace

trajectory load_input(const std::filesystem::path& path) {
  require_input_file(path);
  const std::string ext = lower_extension(path);
  if (ext != ".c3d" && ext != ".trc" && ext != ".csv") {
    throw command_error(path.string() + ": unsupported extension '" + ext + "' (readable: .c3d, .trc, .csv)",
                        exit_code::usage);
  }
  auto t = formats::load_recording(path);
  if (!t) throw command_error(t.err().describe(), exit_code::damaged_input);
  return std::move(*t);
}

void print_reader_warnings(const std::filesystem::path& path, const std::vector<std::string>& warnings) {
  for (const auto& w : warnings) fmt::print(stderr, "knotstream: warning: {}: {}\n", path.string(), w);
}

void save_output(trajectory t, const std::filesystem::path& path) {
  const std::string ext = lower_extension(path);
  if (ext != ".c3d" && ext != ".trc" && ext != ".csv") {
    throw command_error(path.string() + ": unsupported extension '" + ext + "' (writable: .c3d, .trc, .csv)",
                        exit_code::usage);
  }
  if (ext == ".c3d" && t.first_frame < 1) t.first_frame = 1;
  // TRC holds marker positions, TRC and CSV no analog data: what they cannot hold is left out
  // and said so (C3D keeps everything).
  if (ext == ".trc" && t.model_output_count() > 0) {
    fmt::print(stderr, "knotstream: note: {}: TRC holds marker positions only: {} model outputs (joint angles, "
               "moments, ...) are not written; .c3d and .csv keep them\n", path.string(), t.model_output_count());
    t = t.markers_only();
  }
  if (ext != ".c3d" && t.analog.channel_count() > 0) {
    fmt::print(stderr, "knotstream: note: {}: {} holds no analog data: {} analog channels are not written; .c3d keeps "
               "them\n", path.string(), ext == ".trc" ? "TRC" : "CSV", t.analog.channel_count());
  }
  if (auto r = formats::save_recording(t, path); !r) throw command_error(r.err().describe());
}

}  // namespace knotstream::tools

int main(int argc, char** argv) {
  using namespace knotstream;
  using namespace knotstream::tools;
  CLI::App app{"knotstream: inspect, convert, compress and decode motion-capture recordings, and "
               "talk to a running knotstreamd"};
  app.set_version_flag("--version", std::string("knotstream ") + KNOTSTREAM_VERSION);
  app.footer(exit_codes_help());
  app.require_subcommand(1);
  auto commands = registered_commands();
  std::sort(commands.begin(), commands.end(),
            [](const auto& a, const auto& b) { return std::string_view(a.first) < b.first; });
  for (const auto& [name, setup] : commands) setup(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    // --help and --version answer with 0; every command-line error is one status, not CLI11's own.
    const int printed = app.exit(e);
    return printed == 0 ? to_int(exit_code::ok) : to_int(exit_code::usage);
  } catch (const command_error& e) {
    std::fprintf(stderr, "knotstream: error: %s\n", e.what());
    return e.exit_code();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "knotstream: error: %s\n", e.what());
    return to_int(exit_code::failure);
  }
  return to_int(exit_code::ok);
}
