// knotstream: the command-line tool. Each sub-command lives in tools/commands/.
#include <CLI/CLI.hpp>

#include <algorithm>
#include <cstdio>
#include <string_view>

#include "command.hpp"

namespace knotstream::tools {
std::vector<std::pair<const char*, command_setup>>& registered_commands() {
  static std::vector<std::pair<const char*, command_setup>> commands;
  return commands;
}
}  // namespace knotstream::tools

int main(int argc, char** argv) {
  using namespace knotstream::tools;
  CLI::App app{"knotstream: inspect, convert, compress and decode motion-capture recordings, and "
               "talk to a running knotstreamd"};
  app.set_version_flag("--version", std::string("knotstream ") + KNOTSTREAM_VERSION);
  app.require_subcommand(1);
  auto commands = registered_commands();
  std::sort(commands.begin(), commands.end(),
            [](const auto& a, const auto& b) { return std::string_view(a.first) < b.first; });
  for (const auto& [name, setup] : commands) setup(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  } catch (const command_error& e) {
    std::fprintf(stderr, "knotstream: error: %s\n", e.what());
    return e.exit_code();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "knotstream: error: %s\n", e.what());
    return 1;
  }
  return 0;
}
