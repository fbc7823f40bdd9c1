#include "knotstream/client/recorder_stop.hpp"

#include <cmath>

namespace knotstream::client {
namespace {

constexpr const char* k_reason = "recorder.stop_reason";
constexpr const char* k_frame = "recorder.stop_frame";
constexpr const char* k_last_seq = "recorder.last_seq";

// STATS values are f64: a frame number or seq round-trips exactly up to 2^53, far beyond any
// session (2^53 frames at 10 kHz is 28 000 years).
constexpr double k_exact_limit = 9007199254740992.0;

std::optional<std::uint64_t> whole(double v) {
  if (!std::isfinite(v) || v < 0 || v > k_exact_limit || std::floor(v) != v) return std::nullopt;
  return static_cast<std::uint64_t>(v);
}

}  // namespace

protocol::stats to_stats(const recorder_stop& s) {
  protocol::stats out;
  out.entries.push_back({k_reason, double(static_cast<std::uint8_t>(s.reason))});
  out.entries.push_back({k_frame, double(s.frame)});
  if (s.last_seq) out.entries.push_back({k_last_seq, double(*s.last_seq)});
  return out;
}

std::optional<recorder_stop> recorder_stop_of(const protocol::stats& s) {
  std::optional<std::uint64_t> reason, frame, last_seq;
  bool bad = false;
  for (const auto& e : s.entries) {
    auto* slot = e.name == k_reason ? &reason : e.name == k_frame ? &frame : e.name == k_last_seq ? &last_seq : nullptr;
    if (slot == nullptr) continue;
    *slot = whole(e.value);
    bad |= !slot->has_value();
  }
  if (bad || !reason || *reason < 1 || *reason > 255) return std::nullopt;
  recorder_stop out;
  out.reason = static_cast<stop_reason>(*reason);
  out.frame = frame.value_or(0);
  out.last_seq = last_seq;
  return out;
}

std::string to_text(stop_reason r) {
  switch (r) {
    case stop_reason::duration: return "its --duration ran out";
    case stop_reason::interrupt: return "SIGINT";
    case stop_reason::terminate: return "SIGTERM";
  }
  return "reason " + std::to_string(static_cast<unsigned>(r));
}

std::string describe(const recorder_stop& s) {
  return "stopped by the recorder at frame " + std::to_string(s.frame) + " (" + to_text(s.reason) + ")";
}

}  // namespace knotstream::client
