// libFuzzer target: the device byte stream decoder and every payload parser, over untrusted bytes.
// The first byte picks the chunk size, so splits across packets are explored too.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <span>

#include "knotstream/packets/messages.hpp"
#include "knotstream/packets/frame_decoder.hpp"

namespace {

struct checker final : knotstream::packets::stream_handler {
  std::uint64_t last = 0;
  bool have = false;
  void on_frame(knotstream::frame& f) override {
    if (have && f.counter <= last) std::abort();  // the unwrapped counter is strictly monotonic
    if (f.positions_mm.size() != f.status.size() || f.positions_mm.size() > knotstream::packets::k_max_markers)
      std::abort();
    have = true;
    last = f.counter;
  }
  void on_dropped(const knotstream::packets::dropped_range& r) override {
    if (r.count == 0 || (have && r.first <= last)) std::abort();
  }
  void on_reply(const knotstream::packets::packet& p) override {
    namespace kp = knotstream::packets;
    switch (p.id) {
      case kp::msg_id::ack: (void)kp::parse_ack(p.payload); break;
      case kp::msg_id::error: (void)kp::parse_error(p.payload); break;
      case kp::msg_id::identify_reply: (void)kp::parse_identify_reply(p.payload); break;
      case kp::msg_id::status_reply: (void)kp::parse_status_reply(p.payload); break;
      case kp::msg_id::set_rate: (void)kp::parse_set_rate(p.payload); break;
      default: break;
    }
  }
};

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  const std::size_t chunk = 1 + data[0];
  std::span<const std::uint8_t> bytes(data + 1, size - 1);
  knotstream::packets::frame_decoder d;
  checker c;
  for (std::size_t pos = 0; pos < bytes.size(); pos += chunk) {
    d.feed(bytes.subspan(pos, chunk < bytes.size() - pos ? chunk : bytes.size() - pos), c);
  }
  // Also the frame parser straight on the input.
  knotstream::frame f;
  (void)knotstream::packets::parse_frame(bytes, f);
  const auto s = d.stats();
  if (s.packets.bytes_in != bytes.size()) std::abort();
  if (s.packets.bytes_skipped + s.packets.bytes_rejected > s.packets.bytes_in) std::abort();
  return 0;
}
