// `knotstream convert IN OUT`: convert a recording between C3D, TRC and CSV, by extension.
#include <fmt/core.h>

#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>

#include "command.hpp"
#include "knotstream/formats/load.hpp"

namespace {

void setup_convert(CLI::App& app) {
  struct options {
    std::string in, out;
    bool quiet = false;
  };
  auto opt = std::make_shared<options>();
  auto* cmd = app.add_subcommand(
      "convert", "Convert a recording by extension: .c3d or .trc in; .c3d, .trc or .csv out");
  cmd->add_option("in", opt->in, "recording to read (.c3d, .trc)")->required()->check(CLI::ExistingFile);
  cmd->add_option("out", opt->out, "file to write (.c3d, .trc, .csv); replaced if it exists")->required();
  cmd->add_flag("-q,--quiet", opt->quiet, "do not print the reader's warnings and the summary");
  cmd->callback([opt] {
    if (std::filesystem::absolute(opt->in) == std::filesystem::absolute(opt->out)) {
      throw knotstream::tools::command_error("input and output are the same file");
    }
    auto t = knotstream::formats::load_recording(opt->in);
    if (!t) throw knotstream::tools::command_error(t.err().describe());
    if (!opt->quiet) {
      for (const auto& w : t->warnings) fmt::print(stderr, "knotstream: warning: {}: {}\n", opt->in, w);
    }
    auto saved = knotstream::formats::save_recording(*t, opt->out);
    if (!saved) throw knotstream::tools::command_error(saved.err().describe());
    if (!opt->quiet) {
      fmt::print("{} -> {}: {} frames x {} markers at {} Hz\n", opt->in, opt->out, t->frames,
                 t->marker_count(), t->rate_hz);
    }
  });
}

KNOTSTREAM_REGISTER_COMMAND("convert", setup_convert);

}  // namespace
