// `knotstream convert IN OUT`: convert a recording between C3D, TRC and CSV, by extension.
#include <fmt/core.h>

#include <cstdio>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>

#include "command.hpp"
#include "knotstream/client/recording_file.hpp"
#include "knotstream/formats/load.hpp"
#include "recording_io.hpp"

namespace {

using knotstream::tools::command_error;

// A knotstream recording into another of the given format version: the same records (the INDEX
// made anew), re-framed. Then both are decoded and must give the same samples, bit for bit, and the
// same analog data and parameter section.
void convert_recording(const std::string& in, const std::string& out, int version, bool quiet) {
  namespace client = knotstream::client;
  namespace protocol = knotstream::protocol;
  client::recording_file_writer writer;
  protocol::recording_options o;
  o.version = static_cast<std::uint16_t>(version);
  if (auto ok = writer.create(out, o); !ok) throw command_error(ok.err().describe());
  std::optional<knotstream::error> write_error;
  std::uint64_t records = 0;
  auto read = client::read_recording_file(in, [&](const protocol::record& r) {
    if (write_error || std::holds_alternative<protocol::index>(r.body)) return;
    if (auto ok = writer.append(r.body, r.flags); !ok) write_error = ok.err();
    ++records;
  });
  if (!read) throw command_error(read.err().describe(), knotstream::exit_code::damaged_input);
  if (write_error) throw command_error(out + ": " + write_error->describe());
  if (auto ok = writer.close(); !ok) throw command_error(out + ": " + ok.err().describe());
  const auto a = knotstream::tools::scan_recording(in);
  const auto b = knotstream::tools::scan_recording(out);
  // Every session's valid samples, bit for bit (a missing sample's coordinates mean nothing).
  const auto same_samples = [](const knotstream::trajectory& ta, const knotstream::trajectory& tb) {
    bool same = ta.frames == tb.frames && ta.labels == tb.labels && ta.valid == tb.valid &&
                ta.positions_mm.size() == tb.positions_mm.size();
    for (std::size_t i = 0; same && i < ta.positions_mm.size(); ++i) {
      const auto& x = ta.positions_mm[i];
      const auto& y = tb.positions_mm[i];
      same = !ta.valid[i] || (x.x == y.x && x.y == y.y && x.z == y.z);
    }
    // The trial beyond the samples: analog numbers bit for bit with how to read them, and the
    // source's parameter section byte for byte.
    same = same && ta.analog.identical(tb.analog) && ta.parameters == tb.parameters;
    return same;
  };
  bool same = a.sessions.size() == b.sessions.size();
  std::size_t frames = 0;
  for (std::size_t i = 0; same && i < a.sessions.size(); ++i) {
    same = same_samples(a.sessions[i].trajectory, b.sessions[i].trajectory);
    frames += a.sessions[i].trajectory.frames;
  }
  if (!same) {
    throw command_error(out + ": the converted recording does not decode to the same samples",
                        knotstream::exit_code::out_of_bound);
  }
  if (!quiet) {
    fmt::print("{} (version {}, {} bytes) -> {} (version {}, {} bytes): {} records, {} frames, same samples\n", in,
               a.version, a.file_size, out, version, b.file_size, records, frames);
    if (read->corruption) {
      fmt::print(stderr, "knotstream: warning: {}: corrupt after byte {} ({}): converted what came before\n", in,
                 read->complete_size, read->corruption->describe());
    } else if (read->discarded_bytes > 0) {
      fmt::print(stderr, "knotstream: warning: {}: cut short: the last {} bytes were not a whole record\n", in,
                 read->discarded_bytes);
    }
  }
  if (read->corruption) {
    throw command_error(in + ": corrupt after byte " + std::to_string(read->complete_size) +
                            "; the records before the damage were converted",
                        knotstream::exit_code::damaged_input);
  }
}

void setup_convert(CLI::App& app) {
  struct options {
    std::string in, out;
    int file_version = knotstream::protocol::k_recording_version;
    bool quiet = false;
  };
  auto opt = std::make_shared<options>();
  auto* cmd = app.add_subcommand(
      "convert", "Convert a recording by extension: .c3d, .trc or .csv in; .c3d, .trc or .csv out; or a knotstream "
                 "recording (.ksr) into another format version");
  cmd->add_option("in", opt->in, "recording to read (.c3d, .trc, .csv, or .ksr)")->required();
  cmd->add_option("out", opt->out, "file to write (.c3d, .trc, .csv, or .ksr for a .ksr); replaced if it exists")->required();
  cmd->add_option("--file-version", opt->file_version, ".ksr to .ksr: the format version to write (2, or 1)")
      ->check(CLI::IsMember({1, 2}))
      ->capture_default_str();
  cmd->add_flag("-q,--quiet", opt->quiet, "do not print the reader's warnings and the summary");
  cmd->callback([opt] {
    knotstream::tools::require_input_file(opt->in);
    if (std::filesystem::absolute(opt->in) == std::filesystem::absolute(opt->out)) {
      throw command_error("input and output are the same file", knotstream::exit_code::usage);
    }
    if (knotstream::tools::looks_like_recording(opt->in)) {
      if (std::filesystem::path(opt->out).extension() != ".ksr") {
        throw command_error(opt->out + ": a knotstream recording converts to .ksr (use `knotstream decode` for "
                            ".c3d, .trc or .csv)",
                            knotstream::exit_code::usage);
      }
      convert_recording(opt->in, opt->out, opt->file_version, opt->quiet);
      return;
    }
    const auto t = std::make_unique<knotstream::trajectory>(knotstream::tools::load_input(opt->in));
    if (!opt->quiet) knotstream::tools::print_reader_warnings(opt->in, t->warnings);
    knotstream::tools::save_output(*t, opt->out);
    if (!opt->quiet) {
      fmt::print("{} -> {}: {} frames x {} markers at {} Hz\n", opt->in, opt->out, t->frames,
                 t->marker_count(), t->rate_hz);
    }
  });
}

KNOTSTREAM_REGISTER_COMMAND("convert", setup_convert);

}  // namespace
