#include "knotstream/protocol/recording.hpp"

#include <algorithm>

#include "bytes_io.hpp"
#include "knotstream/protocol/crc32c.hpp"
#include "knotstream/protocol/encoder.hpp"

namespace knotstream::protocol {
namespace {

constexpr std::uint8_t k_file_magic[8] = {0x4B, 0x4E, 0x53, 0x54, 0x52, 0x45, 0x43, 0x00};

}  // namespace

void encode_file_header(std::vector<std::uint8_t>& out) {
  const std::size_t start = out.size();
  out.insert(out.end(), std::begin(k_file_magic), std::end(k_file_magic));
  detail::byte_writer w(out);
  w.u16(k_protocol_version);
  w.u16(0);
  w.u32(crc32c(std::span<const std::uint8_t>(out.data() + start, 12)));
}

result<void> check_file_header(std::span<const std::uint8_t> b) {
  if (b.size() < k_file_header_size) return make_error("recording header too short", b.size());
  if (!std::equal(std::begin(k_file_magic), std::end(k_file_magic), b.begin()))
    return make_error("not a knotstream recording (bad magic)", 0);
  if (crc32c(b.first(12)) != detail::load_le(b.data() + 12, 4))
    return make_error("recording header CRC-32C mismatch", 12);
  const auto version = detail::load_le(b.data() + 8, 2);
  if (version == 0 || version > k_protocol_version)
    return make_error("recording version " + std::to_string(version) + " is not supported", 8);
  return {};
}

bool allowed_in_file(std::uint16_t type) noexcept {
  switch (static_cast<record_type>(type)) {
    case record_type::challenge: case record_type::hello: case record_type::welcome:
    case record_type::subscribe: case record_type::resume: case record_type::ping:
    case record_type::pong: case record_type::heartbeat: case record_type::error:
    case record_type::stats_request: case record_type::sync_request: return false;
    default: return true;  // session records, SKIP, STATS, INDEX, and unknown types
  }
}

void recording_writer::begin(std::vector<std::uint8_t>& out) {
  encode_file_header(out);
  size_ = k_file_header_size;
  begun_ = true;
}

result<void> recording_writer::append(const message& m, std::vector<std::uint8_t>& out, std::uint16_t flags) {
  if (!begun_) return make_error("recording_writer::append before begin");
  if (!allowed_in_file(static_cast<std::uint16_t>(type_of(m))))
    return make_error(std::string(to_string(type_of(m))) + " records do not belong in a recording");
  session_validator next = validator_;
  if (auto ok = next.check(m); !ok) return ok;
  const std::size_t before = out.size();
  if (auto ok = encode(m, out, flags); !ok) return ok;
  if (const auto* s = std::get_if<sync>(&m)) sync_points_.push_back({s->seq, s->frame, size_});
  validator_ = std::move(next);
  size_ += out.size() - before;
  return {};
}

void recording_writer::resume(const session_validator& state, std::vector<index_entry> sync_points,
                              std::uint64_t size) {
  validator_ = state;
  sync_points_ = std::move(sync_points);
  size_ = size;
  begun_ = true;
}

result<void> recording_writer::finish(std::vector<std::uint8_t>& out) {
  if (!begun_) return make_error("recording_writer::finish before begin");
  if (sync_points_.size() * 24 > k_max_body_length - 4) return make_error("too many SYNC points for one INDEX");
  const std::size_t before = out.size();
  if (auto ok = encode(index{sync_points_}, out); !ok) return ok;
  size_ += out.size() - before;
  return {};
}

recording_reader::recording_reader(std::uint32_t max_body_length)
    : decoder_(decoder_options{.expect_preamble = false,
                               .max_body_length = max_body_length,
                               .validate_session = true,
                               .accept_type = &allowed_in_file}) {}

feed_result recording_reader::feed(std::span<const std::uint8_t> bytes, std::vector<record>& out) {
  total_ += bytes.size();
  feed_result res;
  if (failure_) {
    res.status = decode_status::error;
    res.failure = failure_;
    return res;
  }
  if (!header_done_) {
    const std::size_t take = std::min(k_file_header_size - header_.size(), bytes.size());
    header_.insert(header_.end(), bytes.begin(), bytes.begin() + std::ptrdiff_t(take));
    bytes = bytes.subspan(take);
    if (header_.size() < k_file_header_size) return res;
    if (auto ok = check_file_header(header_); !ok) {
      failure_ = ok.err();
      res.status = decode_status::error;
      res.failure = failure_;
      return res;
    }
    header_done_ = true;
  }
  const std::size_t first = out.size();
  std::vector<std::uint64_t> offsets;
  res = decoder_.feed(bytes, out, &offsets);
  for (std::size_t i = 0; i < offsets.size(); ++i) {
    if (const auto* s = std::get_if<sync>(&out[first + i].body))
      sync_points_.push_back({s->seq, s->frame, offsets[i] + k_file_header_size});
  }
  if (res.failure) {
    error e = *res.failure;
    e.offset += k_file_header_size;
    failure_ = e;
    res.failure = e;
  }
  return res;
}

std::uint64_t recording_reader::discarded_bytes() const {
  // total_ counts bytes fed after an error too, which the decoder never saw.
  return total_ - complete_offset();
}

std::uint64_t recording_reader::complete_offset() const {
  if (!header_done_) return 0;
  return k_file_header_size + decoder_.complete_offset();
}

recording_contents read_recording(std::span<const std::uint8_t> file) {
  recording_reader reader;
  recording_contents c;
  (void)reader.feed(file, c.records);
  c.discarded_bytes = reader.discarded_bytes();
  c.failure = reader.failure();
  c.sync_points = reader.sync_points();
  return c;
}

}  // namespace knotstream::protocol
