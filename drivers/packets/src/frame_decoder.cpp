#include "knotstream/packets/frame_decoder.hpp"

#include "knotstream/packets/messages.hpp"

namespace knotstream::packets {

void frame_decoder::feed(std::span<const std::uint8_t> bytes, stream_handler& handler,
                          std::int64_t host_time_ns) {
  packets_.feed(bytes);
  while (auto p = packets_.next()) {
    if (p->id != msg_id::frame) {
      ++stats_.replies;
      handler.on_reply(*p);
      continue;
    }
    if (!parse_frame(p->payload, scratch_)) {
      ++stats_.malformed_frames;
      continue;
    }
    const auto wire = static_cast<std::uint32_t>(scratch_.counter);
    std::uint64_t unwrapped = wire;
    if (have_last_) {
      const std::uint32_t last_wire = last_wire_;
      const std::uint32_t d = wire - last_wire;  // forward distance mod 2^32
      if (d == 0) {
        ++stats_.duplicate_frames;
        continue;
      }
      if (d >= 0x80000000u) {
        ++stats_.counter_resets;
        unwrapped = last_ + 1;
      } else {
        unwrapped = last_ + d;
        if (wire < last_wire) ++stats_.counter_wraps;
        if (d > 1) {
          const dropped_range r{last_ + 1, std::uint64_t(d) - 1};
          ++stats_.dropped_ranges;
          stats_.frames_dropped += r.count;
          handler.on_dropped(r);
        }
      }
    }
    have_last_ = true;
    last_ = unwrapped;
    last_wire_ = wire;
    scratch_.counter = unwrapped;
    scratch_.host_time_ns = host_time_ns;
    ++stats_.frames;
    handler.on_frame(scratch_);
  }
}

stream_stats frame_decoder::stats() const {
  stream_stats s = stats_;
  s.packets = packets_.stats();
  return s;
}

}  // namespace knotstream::packets
