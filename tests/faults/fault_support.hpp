#pragma once
// Shared pieces of the fault suite: knotstreamd, knotstream-sim and `knotstream record` as black
// boxes (flags, the protocol, STATS, the Prometheus text), and the accounting every fault test
// ends with: each frame of the session is either delivered within the bound or inside a DROP
// range the recording reports, never both, never neither.
#include <gtest/gtest.h>

#include <array>
#include <atomic>
#include <chrono>
#include <filesystem>
#include <map>
#include <mutex>
#include <optional>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "knotstream/core/trajectory.hpp"
#include "knotstream/formats/load.hpp"
#include "knotstream/protocol/recording.hpp"
#include "knotstream/test/corpus.hpp"
#include "knotstream/test/daemon_process.hpp"
#include "knotstream/test/files.hpp"
#include "knotstream/test/process.hpp"
#include "knotstream/test/test_client.hpp"
#include "knotstream/test/session_check.hpp"
#include "knotstream/test/wait.hpp"

namespace knotstream::faults {

using namespace std::chrono_literals;
using test::child_process;
using test::eventually;
using test::notify_socket;
using test::read_bytes;
using test::read_text;
using test::temp_dir;
using test::wait_until;


/// A recording file's session records (and SKIPs), in file order; adds a failure when the file
/// does not read back cleanly.
inline std::vector<protocol::record> recorded_session(const std::filesystem::path& p) {
  const auto bytes = read_bytes(p);
  auto c = protocol::read_recording(bytes);
  EXPECT_FALSE(c.failure.has_value()) << p << ": " << c.failure->describe();
  EXPECT_EQ(c.discarded_bytes, 0u) << p << ": a torn record at the end";
  std::vector<protocol::record> out;
  for (auto& r : c.records) {
    if (protocol::session_seq(r.body) || std::holds_alternative<protocol::skip>(r.body))
      out.push_back(std::move(r));
  }
  return out;
}

/// A recording loaded once per test binary: what the replay source (at the recording's own rate)
/// and the emulator stream.
inline const trajectory& load_source(const std::filesystem::path& path) {
  static std::map<std::filesystem::path, trajectory> cache;
  auto it = cache.find(path);
  if (it == cache.end()) {
    auto r = formats::load_recording(path);
    if (!r) throw std::runtime_error(r.err().describe());
    it = cache.emplace(path, std::move(r).value()).first;
  }
  return it->second;
}
inline const trajectory& bundled() { return load_source(test::bundled_recording()); }
/// A file of the real corpus (../shared/data/mocap); call KNOTSTREAM_REQUIRE_CORPUS() first.
inline std::filesystem::path corpus_file(const std::string& name) {
  return test::corpus_dir() / name;
}

/// knotstreamd in a child process (the shared launcher, tests/support): construct with
/// KNOTSTREAMD_PATH.
using test::daemon_process;

/// `knotstream record ENDPOINT -o FILE` (optionally --append) in a child process; its summary
/// goes to FILE.out.
inline std::unique_ptr<child_process> start_recorder(const std::string& endpoint,
                                                     const std::string& file, bool append = false) {
  std::vector<std::string> args{"record", endpoint, "-o", file, "-q"};
  if (append) args.push_back("--append");
  return std::make_unique<child_process>(KNOTSTREAM_TOOL_PATH, std::move(args),
                                         std::vector<std::string>{},
                                         child_process::output{file + ".out", {}});
}

/// One STATS of the daemon on `port` as name -> value (empty when it did not answer).
inline std::map<std::string, double> query_stats(std::uint16_t port) {
  std::map<std::string, double> out;
  try {
    test::test_client c(port);
    c.set_timeout(3s);
    c.handshake(protocol::role::viewer, {}, "faults-stats");
    c.send(protocol::subscribe{protocol::delivery::live, {}});
    c.send(protocol::stats_request{});
    for (int i = 0; i < 100000; ++i) {
      auto r = c.next();
      if (!r) break;
      if (const auto* s = std::get_if<protocol::stats>(&r->body)) {
        for (const auto& e : s->entries) out[e.name] = e.value;
        break;
      }
    }
    c.close();
  } catch (const std::exception&) {
    out.clear();
  }
  return out;
}

/// GET `path` from 127.0.0.1:`port` (HTTP/1.0), the whole response; empty on failure.
inline std::string http_get(std::uint16_t port, const std::string& path) {
  try {
    boost::asio::io_context io;
    boost::asio::ip::tcp::socket s(io);
    s.connect({boost::asio::ip::make_address("127.0.0.1"), port});
    const std::string req = "GET " + path + " HTTP/1.0\r\nHost: 127.0.0.1\r\n\r\n";
    boost::asio::write(s, boost::asio::buffer(req));
    std::string resp;
    boost::system::error_code ec;
    std::array<char, 4096> buf{};
    for (;;) {
      const auto n = s.read_some(boost::asio::buffer(buf), ec);
      resp.append(buf.data(), n);
      if (ec) break;
    }
    return resp;
  } catch (const std::exception&) {
    return {};
  }
}

/// The value of an unlabelled sample `name` in Prometheus text, or nullopt.
inline std::optional<double> metric_value(const std::string& text, const std::string& name) {
  std::size_t at = 0;
  while ((at = text.find(name + " ", at)) != std::string::npos) {
    if (at == 0 || text[at - 1] == '\n') return std::stod(text.substr(at + name.size() + 1));
    at += name.size();
  }
  return std::nullopt;
}

/// What a recorded session says it lost, and what the accounting found.
struct session_accounting {
  std::uint64_t first_frame = 0;
  std::uint64_t frame_end = 0;      ///< one past the last frame any KNOTS completed
  std::set<std::uint64_t> dropped;  ///< frames inside DROP records
  std::uint64_t dropped_sum = 0;    ///< sum of DROP lengths (== dropped.size() when none overlap)
  std::uint64_t delivered = 0;      ///< frames with a decoded sample (or nothing valid to decode)
  std::uint64_t neither = 0;        ///< frames neither delivered nor reported dropped
  std::uint64_t both = 0;           ///< frames delivered and reported dropped
  std::uint64_t samples = 0;        ///< samples compared with the source
  std::uint64_t beyond_bound = 0;
  std::uint64_t validity_mismatch =
      0;  ///< delivered frame: a sample where the source has none or v.v.
  double worst_mm = 0;
  std::optional<protocol::end> end;
  std::vector<protocol::device_event> device_events;
};

/// Decode `records` (one session) and account for every frame of [first_frame, frame_end):
/// session frame f shows source frame (f - counter_start) % frames of `source` (counter_start:
/// the device's first counter; nullopt: the session's first frame, as for a replay, which starts
/// at the recording's start), positions passed through `quantise` (the device's wire resolution;
/// identity for a replay).
template <class Q>
session_accounting account(const std::vector<protocol::record>& records, const trajectory& source,
                           std::optional<std::uint64_t> counter_start, Q quantise) {
  session_accounting a;
  const auto d = test::decode_session(records);
  EXPECT_TRUE(d.error.empty()) << d.error;
  if (!d.decoder) {
    ADD_FAILURE() << "no DESCRIPTOR";
    return a;
  }
  a.first_frame = d.first_frame;
  a.end = d.end;
  const std::uint64_t base = counter_start.value_or(d.first_frame);
  double bound = 0;
  for (const auto& r : records) {
    if (const auto* k = std::get_if<protocol::knots>(&r.body))
      a.frame_end = std::max(a.frame_end, k->frame_end);
    if (const auto* x = std::get_if<protocol::drop>(&r.body)) {
      for (auto f = x->frame_begin; f < x->frame_end; ++f) a.dropped.insert(f);
      a.dropped_sum += x->frame_end - x->frame_begin;
    }
    if (const auto* x = std::get_if<protocol::descriptor>(&r.body)) bound = x->error_bound_mm;
    if (const auto* x = std::get_if<protocol::device_event>(&r.body)) a.device_events.push_back(*x);
  }
  for (auto f = a.first_frame; f < a.frame_end; ++f) {
    const auto sf = static_cast<std::size_t>((f - base) % source.frames);
    const auto codec_frame = static_cast<std::int64_t>(f - a.first_frame);
    bool any_valid_source = false, any_sample = false;
    std::uint64_t mismatch = 0;
    for (std::size_t m = 0; m < source.marker_count(); ++m) {
      const auto s = d.sample(m, codec_frame);
      const bool valid = source.is_valid(sf, m);
      any_valid_source |= valid;
      any_sample |= s.has_value();
      if (valid && s) {
        const vec3 want = quantise(source.at(sf, m));
        const double e = distance(*s, want);
        // A model output in its own unit against its own bound (the channel table).
        const bool output = m < d.channels.size() && is_model_output(d.channels[m].kind);
        if (!output) a.worst_mm = std::max(a.worst_mm, e);
        if (e > (output ? d.channels[m].error_bound : bound) * (1 + 1e-9)) ++a.beyond_bound;
        ++a.samples;
      } else if (valid != s.has_value()) {
        ++mismatch;
      }
    }
    const bool delivered = any_sample || !any_valid_source;
    const bool reported = a.dropped.count(f) != 0;
    if (delivered && !reported) ++a.delivered;
    if (delivered && reported && any_sample) ++a.both;
    if (!delivered && !reported) ++a.neither;
    if (delivered && !reported) a.validity_mismatch += mismatch;
  }
  return a;
}

/// A replay of `source` at its own rate.
inline session_accounting account_replay(const std::vector<protocol::record>& records,
                                         const trajectory& source) {
  return account(records, source, std::nullopt, [](const vec3& v) { return v; });
}

/// The standard verdict: nothing lost silently, nothing delivered beyond the bound.
inline void expect_nothing_lost_silently(const session_accounting& a, const std::string& what) {
  EXPECT_EQ(a.neither, 0u) << what << ": frames neither delivered nor reported in a DROP";
  EXPECT_EQ(a.both, 0u) << what << ": frames delivered although reported dropped";
  EXPECT_EQ(a.beyond_bound, 0u) << what << ": samples beyond the bound; worst " << a.worst_mm
                                << " mm";
  EXPECT_EQ(a.validity_mismatch, 0u) << what << ": samples whose validity differs from the source";
  EXPECT_EQ(a.dropped_sum, a.dropped.size()) << what << ": overlapping DROP records";
  if (a.end) {
    EXPECT_EQ(a.end->frames_dropped, a.dropped_sum) << what << ": END's frames_dropped";
  }
  EXPECT_GT(a.samples, 0u) << what;
}

/// Session records keyed by seq, for comparing two recordings (the first of each seq kept).
inline std::map<std::uint64_t, protocol::record> by_seq(
    const std::vector<protocol::record>& records) {
  std::map<std::uint64_t, protocol::record> out;
  for (const auto& r : records) {
    if (auto s = protocol::session_seq(r.body)) out.emplace(*s, r);
  }
  return out;
}

/// True when the seqs are exactly 0..n-1.
inline bool contiguous_from_zero(const std::map<std::uint64_t, protocol::record>& m) {
  return !m.empty() && m.begin()->first == 0 && m.rbegin()->first + 1 == m.size();
}

}  // namespace knotstream::faults
