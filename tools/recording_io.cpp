#include "recording_io.hpp"

#include <algorithm>
#include <array>
#include <fstream>
#include <limits>
#include <span>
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

// Fill the trajectory of a session from its decoded frames.
void build_trajectory(const protocol::descriptor& desc, std::span<const session::decoded_frame> frames,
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
  std::vector<session::decoded_frame> frames;
  std::vector<std::size_t> starts;  // where each session's frames begin in `frames`
  std::vector<session::trial_records> trials;  // each session's trial beyond its samples
  auto summary = client::read_recording_file(path, [&](const protocol::record& r) {
    const auto& m = r.body;
    ++out.records_by_type[protocol::type_of(m)];
    bool fresh = false;  // the DESCRIPTOR of a session other than the current one
    if (const auto* d = std::get_if<protocol::descriptor>(&m)) {
      fresh = out.sessions.empty() || out.sessions.back().descriptor.session != d->session;
      if (fresh) {
        out.sessions.emplace_back();
        out.sessions.back().descriptor = *d;
      }
      ++out.sessions.back().epochs;
    }
    if (fresh) trials.emplace_back();
    if (!trials.empty()) trials.back().on_record(r);
    recording_session* in = out.sessions.empty() ? nullptr : &out.sessions.back();
    if (const auto seq = protocol::session_seq(m)) {
      if (!out.first_seq) out.first_seq = seq;
      out.last_seq = seq;
      if (in != nullptr) {
        ++in->records;
        if (!in->first_seq) in->first_seq = seq;
        in->last_seq = seq;
      }
    }
    if (const auto* d = std::get_if<protocol::descriptor>(&m)) {
      out.descriptors.push_back(*d);
    } else if (const auto* k = std::get_if<protocol::knots>(&m)) {
      out.knot_payload_bytes += k->payload.size();
      out.frames_end = std::max(out.frames_end, k->frame_end);
      if (in != nullptr) in->frames_end = std::max(in->frames_end, k->frame_end);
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
      if (in != nullptr) in->end = *e;
    } else if (std::holds_alternative<protocol::index>(m)) {
      out.has_index = true;
    }
    const auto not_final = decoder.stats().frames_not_final;
    if (auto res = decoder.on_record(r, frames); !res && !out.codec_error) out.codec_error = res.err();
    if (fresh) {
      // The previous session ended without END: its frames past the last final one were counted.
      if (out.sessions.size() > 1) out.sessions[out.sessions.size() - 2].frames_not_final += decoder.stats().frames_not_final - not_final;
      starts.push_back(frames.size());
    }
  });
  if (!summary) throw command_error(summary.err().describe());
  const auto not_final = decoder.stats().frames_not_final;
  decoder.finish(frames);
  if (!out.sessions.empty()) out.sessions.back().frames_not_final += decoder.stats().frames_not_final - not_final;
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
  starts.push_back(frames.size());
  for (std::size_t i = 0; i < out.sessions.size(); ++i) {
    const std::span<const session::decoded_frame> mine(frames.data() + starts[i], starts[i + 1] - starts[i]);
    build_trajectory(out.sessions[i].descriptor, mine, out.sessions[i].trajectory);
    if (auto ok = trials[i].apply(out.sessions[i].descriptor, out.sessions[i].trajectory); !ok && !out.codec_error)
      out.codec_error = ok.err();
    out.analog_values += trials[i].analog_values();
  }
  return out;
}

std::string session_text(const protocol::session_id& id) {
  static constexpr char k_hex[] = "0123456789abcdef";
  std::string s;
  for (const auto b : id) {
    s += k_hex[b >> 4];
    s += k_hex[b & 15];
  }
  return s;
}

std::string how_it_ended(const recording_scan& scan, std::size_t i) {
  const auto& s = scan.sessions.at(i);
  if (s.end) return std::string("END (") + to_text(s.end->reason) + ")";
  if (i + 1 < scan.sessions.size()) return "cut: the daemon's session ended without END";
  if (scan.corruption) return "cut: the file is corrupt after byte " + std::to_string(scan.complete_size);
  if (scan.discarded_bytes > 0) return "cut: the file ends inside a record";
  if (scan.stopped) return client::describe(*scan.stopped);
  return "cut: no END (the file ends)";
}

std::string describe_sessions(const recording_scan& scan) {
  std::string out;
  for (std::size_t i = 0; i < scan.sessions.size(); ++i) {
    const auto& s = scan.sessions[i];
    if (!out.empty()) out += "; ";
    out += "session " + std::to_string(i + 1) + " (id " + session_text(s.descriptor.session) + ", " +
           std::to_string(s.trajectory.frames) + " frames, " + how_it_ended(scan, i);
    if (s.frames_not_final > 0) out += ", " + std::to_string(s.frames_not_final) + " frames never final";
    out += ")";
  }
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

namespace {

// The sessions of a scanned file, their trajectories moved out of `scan`; a corrupt file throws.
std::vector<decoded_recording> decode_sessions(recording_scan& scan, const std::filesystem::path& path) {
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
  std::vector<decoded_recording> all;
  for (std::size_t i = 0; i < scan.sessions.size(); ++i) {
    auto& s = scan.sessions[i];
    decoded_recording out;
    out.session = i + 1;
    out.sessions = scan.sessions.size();
    out.ended = how_it_ended(scan, i);
    out.frames_not_final = s.frames_not_final;
    out.records = scan.sessions.size() > 1 ? s.records : scan.records;  // of several: its own
    out.discarded_bytes = scan.discarded_bytes;
    for (const auto& x : scan.skips) out.skipped_records += x.seq_end - x.seq_begin;
    for (const auto& d : scan.drops) out.dropped_frames += d.frame_end - d.frame_begin;
    out.error_bound_mm = s.descriptor.error_bound_mm;
    out.channels = session::channel_bounds(s.descriptor);
    out.bytes_by_type = scan.bytes_by_type;
    out.trajectory = std::move(s.trajectory);
    all.push_back(std::move(out));
  }
  return all;
}

}  // namespace

std::vector<decoded_recording> read_recording_sessions(const std::filesystem::path& path) {
  auto scan = scan_recording(path);
  return decode_sessions(scan, path);
}

decoded_recording read_recording_as_trajectory(const std::filesystem::path& path) {
  auto scan = scan_recording(path);
  const std::string several = scan.sessions.size() > 1 ? describe_sessions(scan) : "";
  auto all = decode_sessions(scan, path);
  if (all.size() > 1) {
    throw command_error(path.string() + " spans " + std::to_string(all.size()) +
                            " sessions (its daemon was restarted under the recorder): " + several,
                        exit_code::usage);
  }
  return std::move(all.front());
}

}  // namespace knotstream::tools
