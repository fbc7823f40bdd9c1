// knotstream-sim: a pseudo-terminal that behaves like a DVMC-8820-style capture device.
// Command line: docs/device.md §7.
#include <CLI/CLI.hpp>

#include <csignal>
#include <filesystem>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <optional>
#include <thread>

#include "knotstream/core/exit_code.hpp"
#include "knotstream/drivers/replay_file.hpp"
#include "knotstream/sim/pty_server.hpp"

namespace {

knotstream::sim::pty_server* g_server = nullptr;

extern "C" void on_signal(int) {
  if (g_server != nullptr) g_server->stop();
}

void write_fault_log(const knotstream::sim::device_model& model, const std::string& path) {
  std::ofstream out(path);
  for (const auto& f : model.faults()) {
    out << knotstream::sim::fault_name(f.kind) << ' ' << f.counter << ' ';
    switch (f.kind) {
      case knotstream::sim::fault_kind::garbage: out << "bytes=" << f.detail; break;
      case knotstream::sim::fault_kind::bitflip: out << "bit=" << f.detail; break;
      case knotstream::sim::fault_kind::drop:
      case knotstream::sim::fault_kind::undelivered: out << '-'; break;
      case knotstream::sim::fault_kind::low_quality: out << "marker=" << (f.markers.empty() ? 0 : f.markers[0]); break;
      case knotstream::sim::fault_kind::occlusion: {
        out << "markers=";
        for (std::size_t i = 0; i < f.markers.size(); ++i) out << (i ? "," : "") << f.markers[i];
        out << " frames=" << f.detail;
        break;
      }
      case knotstream::sim::fault_kind::stall:
      case knotstream::sim::fault_kind::disconnect: out << "ms=" << f.detail; break;
    }
    out << '\n';
  }
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"knotstream-sim: emulate a DVMC-8820-style capture device on a pseudo-terminal"};
  app.set_version_flag("--version", std::string("knotstream-sim ") + KNOTSTREAM_VERSION);
  app.footer(knotstream::exit_codes_help());
  std::string recording = KNOTSTREAM_SIM_DEFAULT_RECORDING;
  std::string encoding = "int32";
  std::string link, fault_log;
  unsigned rate = 0;
  std::size_t markers = 0;
  bool no_loop = false, quiet = false;
  knotstream::sim::device_config cfg;
  knotstream::sim::fault_config faults;
  app.add_option("-r,--recording", recording, "C3D, TRC or knotstream (.ksr) recording to stream");
  app.add_option("--rate", rate, "initial rate in Hz (60-1000; default: the recording's)")->check(CLI::Range(60, 1000));
  app.add_option("--markers", markers, "stream this many markers: the recording's repeated, 1 m apart")
      ->check(CLI::Range(1, 1024));
  app.add_option("--encoding", encoding, "int32, int24 or float32")->check(CLI::IsMember({"int32", "int24", "float32"}));
  app.add_option("--baud", cfg.link_baud, "line rate the device claims (0: USB, no limit)");
  app.add_option("--link", link, "symlink kept pointing at the current tty");
  app.add_option("--counter-start", cfg.counter_start, "first frame counter");
  app.add_option("--serial", cfg.serial, "serial number reported by identify");
  app.add_flag("--no-loop", no_loop, "stop streaming after the last frame, for good (start is then refused)");
  app.add_flag("--autostart", cfg.autostart, "stream without waiting for start");
  app.add_option("--seed", faults.seed, "seed of every fault");
  app.add_option("--fault-after", faults.fault_after, "no fault before this many frames");
  app.add_option("--fault-before", faults.fault_before, "no fault once this many frames were generated");
  app.add_option("--garbage", faults.garbage, "per-frame probability of garbage bytes")->check(CLI::Range(0.0, 1.0));
  app.add_option("--bitflip", faults.bitflip, "per-frame probability of a flipped bit")->check(CLI::Range(0.0, 1.0));
  app.add_option("--drop", faults.drop, "per-frame probability of a dropped frame")->check(CLI::Range(0.0, 1.0));
  app.add_option("--occlusion", faults.occlusion, "per-frame probability of an occlusion burst")->check(CLI::Range(0.0, 1.0));
  app.add_option("--occlusion-frames", faults.occlusion_frames, "frames per occlusion burst");
  app.add_option("--low-quality", faults.low_quality, "per-frame probability of a low-quality marker")
      ->check(CLI::Range(0.0, 1.0));
  app.add_option("--stall", faults.stall, "per-frame probability of a stall")->check(CLI::Range(0.0, 1.0));
  app.add_option("--stall-ms", faults.stall_ms, "stall length in ms");
  app.add_option("--disconnect-every", faults.disconnect_every_s, "unplug every this many seconds (0: never)");
  app.add_option("--disconnect-ms", faults.disconnect_ms, "unplug length in ms");
  app.add_option("--fault-log", fault_log, "write the injected faults here on exit");
  app.add_flag("--quiet", quiet, "no status lines on stderr");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    // --help and --version answer 0; every command-line error is exit_code::usage.
    return app.exit(e) == 0 ? to_int(knotstream::exit_code::ok) : to_int(knotstream::exit_code::usage);
  }

  try {
    std::optional<knotstream::drivers::recording_cut> cut;
    auto rec = knotstream::drivers::load_replay_recording(recording, &cut);
    if (!rec) {
      std::cerr << "knotstream-sim: " << rec.err().describe() << '\n';
      return to_int(std::filesystem::exists(recording) ? knotstream::exit_code::damaged_input
                                                       : knotstream::exit_code::no_input);
    }
    if (cut) std::cerr << "knotstream-sim: warning: " << recording << ": " << cut->describe() << '\n';
    if (rec->frames == 0 || rec->marker_count() == 0) {
      std::cerr << "knotstream-sim: " << recording << " has no frames or no markers\n";
      return to_int(knotstream::exit_code::failure);
    }
    if (markers != 0) rec = knotstream::sim::widen_recording(*rec, markers);
    cfg.rate_hz = static_cast<std::uint16_t>(rate);
    cfg.loop = !no_loop;
    cfg.frame_encoding = encoding == "int24"     ? knotstream::packets::encoding::int24_centi_mm
                         : encoding == "float32" ? knotstream::packets::encoding::float32_mm
                                                 : knotstream::packets::encoding::int32_centi_mm;
    knotstream::sim::device_model model(std::move(rec).value(), cfg, faults);
    knotstream::sim::pty_options options{link, {}};
    if (!quiet) {
      options.on_end = [&] {
        std::cerr << "knotstream-sim: the recording ended after " << model.recording().frames
                  << " frames (--no-loop): nothing more is streamed, start is refused" << std::endl;
      };
    }
    knotstream::sim::pty_server server(model, std::move(options));
    g_server = &server;
    std::signal(SIGINT, on_signal);
    std::signal(SIGTERM, on_signal);
    std::signal(SIGPIPE, SIG_IGN);
    std::cout << server.tty_path() << std::endl;
    if (!quiet) {
      std::cerr << "knotstream-sim: " << model.identity().labels.size() << " markers at " << model.rate_hz()
                << " Hz from " << recording << (link.empty() ? "" : ", link " + link) << '\n';
    }
    server.run();
    g_server = nullptr;
    const auto& c = model.counters();
    if (!quiet) {
      std::cerr << "knotstream-sim: sent " << c.frames_sent << " frames; faults: garbage " << c.garbage_bytes
                << " bytes, bitflips " << c.bitflips << ", drops " << c.drops << ", occlusion bursts "
                << c.occlusion_bursts << ", stalls " << c.stalls << ", disconnects " << c.disconnects << " ("
                << c.frames_lost_unplugged << " frames lost unplugged); " << c.frames_undelivered
                << " frames written to the tty but not read from it (lost when it was pulled, or at exit)\n";
    }
    if (!fault_log.empty()) write_fault_log(model, fault_log);
    return 0;
  } catch (const std::exception& e) {
    std::cerr << "knotstream-sim: " << e.what() << '\n';
    return 1;
  }
}
