#include "recording_io.hpp"

#include <algorithm>
#include <array>
#include <fstream>
#include <limits>
#include <variant>

#include "command.hpp"
#include "knotstream/client/recording_file.hpp"
#include "knotstream/session/bound_check.hpp"
#include "knotstream/session/sample_decoder.hpp"
#include "knotstream/session/trial_records.hpp"
#include "knotstream/core/frame.hpp"
#include "knotstream/protocol/recording.hpp"

namespace knotstream::tools {
namespace {

// Fill the trajectory of the first epoch from the decoded frames.
void build_trajectory(const protocol::descriptor& desc, const std::vector<session::decoded_frame>& frames,
                      knotstream::trajectory& t) {
  t.labels = desc.labels;
  t.rate_hz = desc.rate_hz;
  t.first_frame = static_cast<std::int64_t>(desc.first_frame);
  std::uint64_t last = desc.first_frame;
  for (const auto& f : frames) last = std::max(last, f.frame + 1);
  t.resize(static_cast<std::size_t>(last - desc.first_frame));
  for (const auto& f : frames) {
    if (f.frame < desc.first_frame) continue;
    const std::size_t row = static_cast<std::size_t>(f.frame - desc.first_frame);
    for (std::size_t m = 0; m < t.marker_count() && m < f.valid.size(); ++m) {
      if (!f.valid[m]) continue;
      t.positions_mm[t.index(row, m)] = f.positions_mm[m];
      t.valid[t.index(row, m)] = 1;
    }
  }
}

}  // namespace

recording_scan scan_recording(const std::filesystem::path& path) {
  recording_scan out;
  session::sample_decoder decoder;
  session::trial_records trial;
  std::vector<session::decoded_frame> frames;
  auto summary = client::read_recording_file(path, [&](const protocol::record& r) {
    const auto& m = r.body;
    trial.on_record(r);
    ++out.records_by_type[protocol::type_of(m)];
    if (const auto seq = protocol::session_seq(m)) {
      if (!out.first_seq) out.first_seq = seq;
      out.last_seq = seq;
    }
    if (const auto* d = std::get_if<protocol::descriptor>(&m)) {
      out.descriptors.push_back(*d);
    } else if (const auto* k = std::get_if<protocol::knots>(&m)) {
      out.knot_payload_bytes += k->payload.size();
      out.frames_end = std::max(out.frames_end, k->frame_end);
    } else if (const auto* g = std::get_if<protocol::gap>(&m)) {
      out.gaps.push_back(*g);
    } else if (const auto* d = std::get_if<protocol::drop>(&m)) {
      out.drops.push_back(*d);
    } else if (const auto* s = std::get_if<protocol::skip>(&m)) {
      out.skips.push_back(*s);
    } else if (const auto* e = std::get_if<protocol::device_event>(&m)) {
      out.device_events.push_back(*e);
    } else if (const auto* t = std::get_if<protocol::time_sync>(&m)) {
      if (!out.first_time) out.first_time = *t;
      out.last_time = *t;
    } else if (const auto* e = std::get_if<protocol::end>(&m)) {
      out.end = *e;
    } else if (std::holds_alternative<protocol::index>(m)) {
      out.has_index = true;
    }
    if (auto res = decoder.on_record(r, frames); !res && !out.codec_error) out.codec_error = res.err();
  });
  if (!summary) throw command_error(summary.err().describe());
  decoder.finish(frames);
  out.file_size = summary->file_size;
  out.bytes_by_type = summary->bytes_by_type;
  out.version = summary->version;
  out.complete_size = summary->complete_size;
  out.discarded_bytes = summary->discarded_bytes;
  out.corruption = summary->corruption;
  out.sync_points = summary->sync_points;
  out.records = summary->records;
  out.stopped = summary->stopped;
  out.knots = decoder.stats().knots;
  out.undecoded_batches = decoder.stats().batches_unusable;
  if (!out.descriptors.empty()) {
    build_trajectory(out.descriptors.front(), frames, out.trajectory);
    if (auto ok = trial.apply(out.descriptors.front(), out.trajectory); !ok && !out.codec_error) out.codec_error = ok.err();
  }
  out.analog_values = trial.analog_values();
  return out;
}

bool looks_like_recording(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::array<std::uint8_t, protocol::k_file_header_size> head{};
  if (!in.read(reinterpret_cast<char*>(head.data()), head.size())) return false;
  return protocol::check_file_header(head).ok();
}

const char* to_text(protocol::end_reason r) noexcept {
  switch (r) {
    case protocol::end_reason::shutdown: return "server shutdown";
    case protocol::end_reason::source_ended: return "source ended";
    case protocol::end_reason::error: return "error";
  }
  return "unknown";
}

const char* to_text(protocol::drop_reason r) noexcept {
  switch (r) {
    case protocol::drop_reason::device_reported: return "device reported";
    case protocol::drop_reason::counter_jump: return "frame counter jump";
    case protocol::drop_reason::host_overflow: return "host overflow";
  }
  return "unknown";
}

const char* to_text(protocol::skip_reason r) noexcept {
  switch (r) {
    case protocol::skip_reason::live_policy: return "live policy";
    case protocol::skip_reason::expired: return "expired";
    case protocol::skip_reason::late_join: return "late join";
  }
  return "unknown";
}

const char* to_text(protocol::device_event_kind k) noexcept {
  switch (k) {
    case protocol::device_event_kind::connected: return "connected";
    case protocol::device_event_kind::disconnected: return "disconnected";
    case protocol::device_event_kind::error: return "error";
  }
  return "unknown";
}

const char* to_text(codec::spline_kind k) noexcept {
  // By the serialised value (never renumbered), so that a kind this build does not name yet
  // still prints as what it is.
  switch (static_cast<std::uint8_t>(k)) {
    case 1: return "hermite_stream";
    case 2: return "natural_cubic_offline";
    case 3: return "natural_cubic_sync";
  }
  return "unknown";
}

decoded_recording read_recording_as_trajectory(const std::filesystem::path& path) {
  auto scan = scan_recording(path);
  if (scan.corruption) {
    throw command_error(path.string() + ": corrupt after byte " + std::to_string(scan.complete_size) + ": " +
                            scan.corruption->describe(),
                        exit_code::damaged_input);
  }
  if (scan.codec_error) {
    throw command_error(path.string() + ": " + scan.codec_error->describe(), exit_code::damaged_input);
  }
  if (scan.descriptors.empty()) {
    throw command_error(path.string() + ": no DESCRIPTOR record: not a session recording", exit_code::damaged_input);
  }
  decoded_recording out;
  out.trajectory = std::move(scan.trajectory);
  out.records = scan.records;
  out.discarded_bytes = scan.discarded_bytes;
  for (const auto& s : scan.skips) out.skipped_records += s.seq_end - s.seq_begin;
  for (const auto& d : scan.drops) out.dropped_frames += d.frame_end - d.frame_begin;
  out.error_bound_mm = scan.descriptors.front().error_bound_mm;
  out.channels = session::channel_bounds(scan.descriptors.front());
  out.bytes_by_type = scan.bytes_by_type;
  return out;
}

}  // namespace knotstream::tools
