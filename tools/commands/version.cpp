// `knotstream version`: what this build is, for bug reports.
#include <cstdio>

#include "command.hpp"

namespace {

void setup_version(CLI::App& app) {
  auto* cmd = app.add_subcommand("version", "Print the version of this build");
  cmd->callback([] { std::printf("knotstream %s\n", KNOTSTREAM_VERSION); });
}

KNOTSTREAM_REGISTER_COMMAND("version", setup_version);

}  // namespace
