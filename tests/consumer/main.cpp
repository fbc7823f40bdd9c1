// What another team's program does with the installed package: the marker positions (xyz, mm)
// of a recording file (decode_file) and of a live session (decode_live), each in about a dozen
// lines, with the default options against a default knotstreamd. Checked against the expected
// decode beside the test vector (docs/test-vectors/*.csv, docs/formats.md's CSV).
//   consumer FILE.ksr FILE.csv [KNOTSTREAMD LOG]
// With KNOTSTREAMD: it is started with nothing but `--replay FILE.ksr --port 0 --log-file LOG`
// and a client with the default client_options reads the first frames of its session.
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <boost/asio/io_context.hpp>
#include <boost/asio/steady_timer.hpp>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "knotstream/client/connection.hpp"
#include "knotstream/client/recording_file.hpp"
#include "knotstream/session/sample_decoder.hpp"

namespace ks = knotstream;

struct positions {
  std::vector<std::string> labels;
  std::vector<ks::session::decoded_frame> frames;  // frame number, then xyz (mm) and valid per marker
};

// ---- The two things a program does: a file's positions, a live session's positions.

positions decode_file(const std::string& path) {
  positions p;
  ks::session::sample_decoder decoder;
  auto read = ks::client::read_recording_file(path, [&](const ks::protocol::record& r) {
    if (auto ok = decoder.on_record(r, p.frames); !ok) throw std::runtime_error(ok.err().describe());
  });
  if (!read) throw std::runtime_error(read.err().describe());
  if (read->corruption) throw std::runtime_error(read->corruption->describe());
  decoder.finish(p.frames);
  p.labels = decoder.labels();
  return p;
}

positions decode_live(std::uint16_t port, std::size_t frame_count) {
  positions p;
  ks::session::sample_decoder decoder;
  boost::asio::io_context io;
  ks::client::client_options options;  // the defaults: loopback, every channel, every record
  options.port = port;
  std::string ended;
  std::optional<ks::client::connection> c;
  c.emplace(io.get_executor(), options, ks::client::client_handler{
      .on_record = [&](const ks::protocol::record& r) {
        (void)decoder.on_record(r, p.frames);
        if (p.frames.size() >= frame_count) c->stop();
      },
      .on_state = [&](ks::client::connection_state s, const std::string& why) {
        if (s == ks::client::connection_state::stopped) ended = why;
      }});
  boost::asio::steady_timer give_up(io, std::chrono::seconds(30));
  give_up.async_wait([&](auto) { c->stop(); });
  c->start();
  while (p.frames.size() < frame_count && ended.empty() && io.run_one()) {}
  give_up.cancel();
  io.run();
  if (p.frames.size() < frame_count) throw std::runtime_error("live: " + std::to_string(p.frames.size()) + " frames, then: " + ended);
  p.labels = decoder.labels();
  return p;
}

// ---- The test around them.

struct csv_row {
  long frame = 0;
  std::vector<std::optional<double>> values;  // x, y, z of each marker; empty = not seen
};

std::vector<csv_row> read_csv(const std::string& path, std::vector<std::string>& labels) {
  std::ifstream in(path);
  std::string line;
  if (!std::getline(in, line)) throw std::runtime_error(path + ": empty");
  std::vector<std::string> header;
  for (std::stringstream s(line); std::getline(s, line, ',');) header.push_back(line);
  for (std::size_t i = 2; i + 2 < header.size(); i += 3) labels.push_back(header[i].substr(0, header[i].size() - 2));
  std::vector<csv_row> rows;
  while (std::getline(in, line)) {
    csv_row r;
    std::vector<std::string> cells;
    std::stringstream s(line);
    for (std::string cell; std::getline(s, cell, ',');) cells.push_back(cell);
    cells.resize(header.size());
    r.frame = std::stol(cells[0]);
    for (std::size_t i = 2; i < cells.size(); ++i) {
      r.values.push_back(cells[i].empty() ? std::nullopt : std::optional<double>(std::strtod(cells[i].c_str(), nullptr)));
    }
    rows.push_back(std::move(r));
  }
  return rows;
}

int failures = 0;
void expect(bool ok, const std::string& what) {
  if (!ok) {
    std::fprintf(stderr, "consumer: FAILED: %s\n", what.c_str());
    ++failures;
  }
}

// `got` against the CSV rows: the labels, and each frame's positions within `tolerance_mm` of its
// row (the row of its frame number, or live, where the daemon numbers frames from its own
// counter, the row as many frames on from the first), seen exactly where the row has values.
void compare(const char* what, const positions& got, const std::vector<std::string>& labels,
             const std::vector<csv_row>& rows, double tolerance_mm, bool by_frame_number) {
  expect(got.labels == labels, std::string(what) + ": the labels are the CSV's");
  std::size_t checked = 0;
  double worst = 0;
  for (const auto& f : got.frames) {
    const std::size_t row = by_frame_number ? std::size_t(long(f.frame) - rows.front().frame)
                                            : std::size_t(f.frame - got.frames.front().frame);
    if (row >= rows.size()) continue;
    const auto& r = rows[row];
    if (by_frame_number) expect(r.frame == long(f.frame), std::string(what) + ": frame " + std::to_string(f.frame));
    for (std::size_t m = 0; m < labels.size() && m < f.valid.size(); ++m) {
      const auto& x = r.values[3 * m];
      expect(bool(f.valid[m]) == x.has_value(), std::string(what) + ": frame " + std::to_string(f.frame) + " " +
                                                    labels[m] + " seen as in the CSV");
      if (!f.valid[m] || !x) continue;
      const double dx = f.positions_mm[m].x - *x, dy = f.positions_mm[m].y - *r.values[3 * m + 1],
                   dz = f.positions_mm[m].z - *r.values[3 * m + 2];
      worst = std::max(worst, std::sqrt(dx * dx + dy * dy + dz * dz));
      ++checked;
    }
  }
  expect(checked > 0, std::string(what) + ": some positions compared");
  expect(worst <= tolerance_mm, std::string(what) + ": largest distance from the CSV " + std::to_string(worst) + " mm");
  std::printf("consumer: %s: %zu frames, %zu positions within %g mm of the CSV (largest %g mm)\n", what,
              got.frames.size(), checked, tolerance_mm, worst);
}

std::uint16_t wait_for_port(const std::string& log_path) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  const std::string marker = "listening on 127.0.0.1:";
  while (std::chrono::steady_clock::now() < deadline) {
    std::ifstream in(log_path);
    for (std::string line; std::getline(in, line);) {
      if (const auto at = line.find(marker); at != std::string::npos) return std::uint16_t(std::stoul(line.substr(at + marker.size())));
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));  // polling the log for a condition
  }
  throw std::runtime_error("knotstreamd did not say where it listens (" + log_path + ")");
}

int main(int argc, char** argv) try {
  if (argc != 3 && argc != 5) {
    std::fprintf(stderr, "usage: consumer FILE.ksr FILE.csv [KNOTSTREAMD LOG]\n");
    return 2;
  }
  const std::string ksr = argv[1], csv = argv[2];
  std::vector<std::string> labels;
  const auto rows = read_csv(csv, labels);

  // The file: every frame, exactly the expected decode.
  const auto file = decode_file(ksr);
  expect(file.frames.size() == rows.size(), "the file decodes to one frame per CSV row");
  compare("file", file, labels, rows, 0.0, true);

  if (argc == 5) {
    // A default daemon replaying that file (its default bound, 5 mm, around the file's frames):
    // the first 50 frames its session sends a default client.
    const std::string daemon = argv[3], log = argv[4];
    std::remove(log.c_str());
    std::vector<std::string> args = {daemon, "--replay", ksr, "--port", "0", "--log-file", log};
    std::vector<char*> av;
    for (auto& a : args) av.push_back(a.data());
    av.push_back(nullptr);
    pid_t pid = 0;
    if (posix_spawn(&pid, daemon.c_str(), nullptr, nullptr, av.data(), environ) != 0) throw std::runtime_error("cannot start " + daemon);
    std::optional<positions> live;
    std::string error;
    try {
      live = decode_live(wait_for_port(log), 50);
    } catch (const std::exception& e) {
      error = e.what();
    }
    ::kill(pid, SIGTERM);
    int status = 0;
    ::waitpid(pid, &status, 0);
    if (!live) throw std::runtime_error(error);
    expect(live->frames.size() >= 50, "50 live frames");
    compare("live", *live, labels, rows, 5.0 + 1e-9, false);
    expect(WIFEXITED(status) && WEXITSTATUS(status) == 0, "knotstreamd exits 0 on SIGTERM");
  }
  if (failures) return 1;
  std::puts("consumer: ok");
  return 0;
} catch (const std::exception& e) {
  std::fprintf(stderr, "consumer: error: %s\n", e.what());
  return 1;
}
