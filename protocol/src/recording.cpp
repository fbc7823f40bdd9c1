#include "knotstream/protocol/recording.hpp"

#include <algorithm>
#include <cmath>

#include "bytes_io.hpp"
#include "knotstream/protocol/crc32c.hpp"
#include "knotstream/protocol/encoder.hpp"

namespace knotstream::protocol {
namespace {

constexpr std::uint8_t k_file_magic[8] = {0x4B, 0x4E, 0x53, 0x54, 0x52, 0x45, 0x43, 0x00};

std::size_t varint_size(std::uint64_t v) {
  std::size_t n = 1;
  while (v >= 0x80) {
    v >>= 7;
    ++n;
  }
  return n;
}

// A version 2 block's length prefix, read from the start of `data`: the value and its size, or
// nullopt while incomplete; an invalid prefix is reported through `bad`.
std::optional<std::pair<std::uint64_t, std::size_t>> block_length(std::span<const std::uint8_t> data, bool& bad) {
  std::uint64_t v = 0;
  for (std::size_t i = 0; i < 10; ++i) {
    if (i >= data.size()) return std::nullopt;
    const std::uint8_t b = data[i];
    v |= std::uint64_t(b & 0x7F) << (7 * i);
    if ((b & 0x80) == 0) {
      if (b == 0 && i > 0) break;  // not minimal
      return std::pair{v, i + 1};
    }
  }
  bad = true;
  return std::nullopt;
}

// The offset in `tail` of a complete version 2 block that ends exactly at the end of `tail` (its
// length, records and a valid CRC), searched from offset 1 on. The length must match the bytes
// left to the end exactly, so a CRC is computed only where it does (rarely, in bytes that are
// not a block).
std::optional<std::size_t> block_ending_at_end(std::span<const std::uint8_t> tail) {
  for (std::size_t at = 1; at + 6 <= tail.size(); ++at) {
    bool bad = false;
    const auto len = block_length(tail.subspan(at), bad);
    if (!len || len->first == 0 || len->first > k_max_block_length) continue;
    const std::uint64_t size = len->second + len->first + 4;
    if (size != tail.size() - at) continue;
    const auto block = tail.subspan(at);
    if (crc32c(block.first(block.size() - 4)) == detail::load_le(block.data() + block.size() - 4, 4)) return at;
  }
  return std::nullopt;
}

}  // namespace

void encode_file_header(std::vector<std::uint8_t>& out, std::uint16_t version) {
  const std::size_t start = out.size();
  out.insert(out.end(), std::begin(k_file_magic), std::end(k_file_magic));
  detail::byte_writer w(out);
  w.u16(version);
  w.u16(0);
  w.u32(crc32c(std::span<const std::uint8_t>(out.data() + start, 12)));
}

result<std::uint16_t> check_file_header(std::span<const std::uint8_t> b) {
  if (b.size() < k_file_header_size) return make_error("recording header too short", b.size());
  if (!std::equal(std::begin(k_file_magic), std::end(k_file_magic), b.begin()))
    return make_error("not a knotstream recording (bad magic)", 0);
  if (crc32c(b.first(12)) != detail::load_le(b.data() + 12, 4))
    return make_error("recording header CRC-32C mismatch", 12);
  const auto version = static_cast<std::uint16_t>(detail::load_le(b.data() + 8, 2));
  if (version == 0 || version > k_max_recording_version)
    return make_error("recording version " + std::to_string(version) + " is not supported (this build reads 1-" +
                          std::to_string(k_max_recording_version) + ")",
                      8);
  return version;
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

// ---- version 2 bookkeeping shared by writer and reader ------------------------------------------

void recording_position::account(const message& m) {
  if (const auto* d = std::get_if<descriptor>(&m)) {
    // A new session starts with a fresh decoder, which matches a fresh encoder (spec §6.3).
    const bool new_session = !compact.session || *compact.session != d->session;
    step.on_descriptor(new_session);
    if (new_session) last_seek_frame = d->first_frame;
    rate_hz = d->rate_hz;
  } else if (std::holds_alternative<skip>(m)) {
    step.on_skip();
  } else if (const auto* y = std::get_if<sync>(&m)) {
    step.on_sync(!y->state.empty());
    if (!y->state.empty()) last_seek_frame = y->frame;
  }
  compact.account(m);
}

// ---- writer ------------------------------------------------------------------------------------

recording_writer::recording_writer(recording_options options) : options_(options) {
  pos_.version = options_.version;
}

void recording_writer::begin(std::vector<std::uint8_t>& out) {
  encode_file_header(out, pos_.version);
  pos_.size = k_file_header_size;
  begun_ = true;
}

result<void> recording_writer::append(const message& m, std::vector<std::uint8_t>& out, std::uint16_t flags) {
  if (!begun_) return make_error("recording_writer::append before begin");
  if (!allowed_in_file(static_cast<std::uint16_t>(type_of(m))))
    return make_error(std::string(to_string(type_of(m))) + " records do not belong in a recording");
  return pos_.version == 1 ? append_v1(m, out, flags) : append_v2(m, out, flags);
}

result<void> recording_writer::append_v1(const message& m, std::vector<std::uint8_t>& out, std::uint16_t flags) {
  if (const auto* y = std::get_if<sync>(&m); y && y->state.empty())
    return make_error("a SYNC without its state (a version 2 bare SYNC) cannot be written in version 1, whose "
                      "readers apply every SYNC's state");
  session_validator next = pos_.validator;
  if (auto ok = next.check(m); !ok) return ok;
  const std::size_t before = out.size();
  if (auto ok = encode(m, out, flags); !ok) return ok;
  if (const auto* s = std::get_if<sync>(&m)) pos_.sync_points.push_back({s->seq, s->frame, pos_.size});
  pos_.validator = std::move(next);
  pos_.size += out.size() - before;
  return {};
}

result<void> recording_writer::append_v2(const message& m, std::vector<std::uint8_t>& out, std::uint16_t flags) {
  const auto type = static_cast<std::uint16_t>(type_of(m));
  if (type > k_max_compact_type)
    return make_error("record type " + std::to_string(type) + " cannot be written in a version 2 recording");
  session_validator next = pos_.validator;
  if (auto ok = next.check(m); !ok) return ok;

  // A GAP right after its batch rides in the KNOTS record (§9.4); anything else ends the batch.
  if (const auto* g = std::get_if<gap>(&m); g && held_ && held_->gaps.size() < k_max_carried_gaps &&
                                            held_->flags == flags && g->seq == held_->k.seq + 1 + held_->gaps.size()) {
    held_->gaps.push_back(*g);
    pos_.validator = std::move(next);
    pos_.account(m);
    return {};
  }
  if (held_) write_held(out);
  if (const auto* k = std::get_if<knots>(&m)) {
    // Checked now, written with its GAPs when the next record (or a flush) comes.
    scratch_.clear();
    if (auto ok = encode_compact_knots(*k, {}, pos_.compact, compact_options{true, false}, scratch_); !ok) return ok;
    held_ = held_knots{*k, flags, pos_.compact, {}};
    pos_.validator = std::move(next);
    pos_.account(m);
    return {};
  }

  // A SYNC keeps its state where a reader could not do without it, and at seek points.
  compact_options co;
  co.implicit_frame_begin = true;
  bool seek_point = false;
  if (const auto* y = std::get_if<sync>(&m)) {
    // With the slack, a SYNC a little short of the interval (a SYNC's frame trails its cadence
    // by the codec's latency) still counts as due.
    const double slack = std::min(0.5, options_.seek_interval_s / 2);
    const double frames = (options_.seek_interval_s - slack) * pos_.rate_hz;
    const bool at_position = pos_.compact.position && *pos_.compact.position == y->frame;
    const bool recent = pos_.last_seek_frame && y->frame >= *pos_.last_seek_frame &&
                        double(y->frame - *pos_.last_seek_frame) < frames;
    co.elide_sync_state = y->state.empty() || (pos_.step.sync_may_be_bare(!recent) && at_position);
    if (co.elide_sync_state && !(pos_.step.in_step() && at_position))
      return make_error("a SYNC without a state where a reader could not continue without one");
    seek_point = !co.elide_sync_state;
  }

  scratch_.clear();
  if (auto ok = encode_compact_body(m, pos_.compact, co, scratch_); !ok) return ok;
  // A seek point starts its block, so that the INDEX can point a reader at it.
  if (seek_point) {
    flush(out);
    const auto& y = std::get<sync>(m);
    pos_.sync_points.push_back({y.seq, y.frame, pos_.size});
  }
  put_record(type, flags, out);
  pos_.validator = std::move(next);
  if (co.elide_sync_state) {
    sync bare = std::get<sync>(m);
    bare.state.clear();
    pos_.account(bare);
  } else {
    pos_.account(m);
  }
  return {};
}

// The record in scratch_ into the open block, closing the block first when it would outgrow the
// block size and after when it has reached it.
void recording_writer::put_record(std::uint16_t type, std::uint16_t flags, std::vector<std::uint8_t>& out) {
  const std::size_t record_size = 1 + varint_size(scratch_.size()) + scratch_.size();
  if (!block_.empty() && block_.size() + record_size > options_.block_bytes) close_block(out);
  detail::byte_writer w(block_);
  w.u8(static_cast<std::uint8_t>(type | ((flags & k_flag_resent) != 0 ? k_compact_resent_bit : 0)));
  w.varint(scratch_.size());
  w.raw(scratch_);
  if (block_.size() >= options_.block_bytes) close_block(out);
}

void recording_writer::write_held(std::vector<std::uint8_t>& out) {
  auto h = std::move(*held_);
  held_.reset();
  scratch_.clear();
  // Checked when it was appended (and each GAP against it): this cannot fail.
  const auto ok = encode_compact_knots(h.k, h.gaps, h.before, compact_options{true, false}, scratch_);
  (void)ok;
  put_record(static_cast<std::uint16_t>(record_type::knots), h.flags, out);
}

void recording_writer::flush(std::vector<std::uint8_t>& out) {
  if (pos_.version == 1) return;
  if (held_) write_held(out);
  close_block(out);
}

void recording_writer::close_block(std::vector<std::uint8_t>& out) {
  if (block_.empty()) return;
  const std::size_t start = out.size();
  detail::byte_writer w(out);
  w.varint(block_.size());
  w.raw(block_);
  w.u32(crc32c(std::span<const std::uint8_t>(out.data() + start, out.size() - start)));
  pos_.size += out.size() - start;
  block_.clear();
}

void recording_writer::resume(const recording_position& position) {
  pos_ = position;
  block_.clear();
  held_.reset();
  begun_ = true;
}

result<void> recording_writer::finish(std::vector<std::uint8_t>& out) {
  if (!begun_) return make_error("recording_writer::finish before begin");
  if (pos_.sync_points.size() * 24 > k_max_body_length - 4) return make_error("too many SYNC points for one INDEX");
  const index idx{pos_.sync_points};
  if (pos_.version == 1) {
    const std::size_t before = out.size();
    if (auto ok = encode(idx, out); !ok) return ok;
    pos_.size += out.size() - before;
    return {};
  }
  flush(out);
  if (auto ok = append_v2(idx, out, 0); !ok) return ok;
  flush(out);
  return {};
}

// ---- reader ------------------------------------------------------------------------------------

recording_reader::recording_reader(std::uint32_t max_body_length)
    : max_body_length_(std::min(max_body_length, k_max_body_length)),
      decoder_(decoder_options{.expect_preamble = false,
                               .max_body_length = max_body_length,
                               .validate_session = true,
                               .accept_type = &allowed_in_file}) {}

feed_result recording_reader::feed(std::span<const std::uint8_t> bytes, std::vector<record>& out,
                                   std::vector<std::uint64_t>* sizes) {
  sizes_ = sizes;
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
    auto version = check_file_header(header_);
    if (!version) {
      failure_ = version.err();
      res.status = decode_status::error;
      res.failure = failure_;
      return res;
    }
    version_ = *version;
    header_done_ = true;
    complete_v2_ = k_file_header_size;
    v2_.version = version_;
    v2_.size = k_file_header_size;
  }
  if (version_ == 2) return feed_v2(bytes, out);
  const std::size_t first = out.size();
  std::vector<std::uint64_t> offsets;
  res = decoder_.feed(bytes, out, &offsets);
  for (std::size_t i = 0; i < offsets.size(); ++i) {
    if (const auto* s = std::get_if<sync>(&out[first + i].body))
      sync_points_.push_back({s->seq, s->frame, offsets[i] + k_file_header_size});
    if (sizes) {
      const std::uint64_t next = i + 1 < offsets.size() ? offsets[i + 1] : decoder_.complete_offset();
      sizes->push_back(next - offsets[i]);
    }
  }
  if (res.failure) {
    error e = *res.failure;
    e.offset += k_file_header_size;
    failure_ = e;
    res.failure = e;
  }
  return res;
}

// The bytes kept for a partial block are dropped by the caller, not here: decode_block may be
// reading them (feed_v2's first loop decodes a span of pending_).
void recording_reader::fail_v2(std::string message, std::uint64_t offset) {
  failure_ = make_error(std::move(message), offset);
}

// Decode one whole block at the start of `data` (its length prefix included), appending its
// records; returns the bytes it took (0: incomplete, or an error was recorded).
std::size_t recording_reader::decode_block(std::span<const std::uint8_t> data, std::vector<record>& out,
                                           feed_result& res) {
  bool bad = false;
  const auto len = block_length(data, bad);
  if (bad) {
    fail_v2("malformed block length", complete_v2_);
    return 0;
  }
  if (!len) return 0;
  const auto [content, prefix] = *len;
  if (content == 0 || content > k_max_block_length || content > std::uint64_t(max_body_length_) + 64) {
    fail_v2("block length " + std::to_string(content) + " is out of range", complete_v2_);
    return 0;
  }
  const std::size_t size = prefix + static_cast<std::size_t>(content) + 4;
  if (data.size() < size) return 0;
  const auto block = data.first(size);
  if (crc32c(block.first(size - 4)) != detail::load_le(block.data() + size - 4, 4)) {
    fail_v2("block CRC-32C mismatch", complete_v2_ + size - 4);
    return 0;
  }
  detail::byte_reader r(block.subspan(prefix, static_cast<std::size_t>(content)));
  recording_position next = v2_;
  std::vector<index_entry> syncs;
  std::vector<gap> gaps;
  const std::size_t first_out = out.size();
  const std::size_t first_size = sizes_ ? sizes_->size() : 0;
  while (!r.at_end()) {
    const std::uint64_t at = complete_v2_ + prefix + r.pos();
    const std::uint8_t tf = r.u8();
    const std::uint16_t type = tf & k_max_compact_type;
    const std::uint64_t n = r.varint();
    std::span<const std::uint8_t> body;
    if (r.failed() || n > max_body_length_ || !r.take(static_cast<std::size_t>(n), body)) {
      fail_v2("record runs past the end of its block", at);
      break;
    }
    const char* name = to_string(static_cast<record_type>(type));
    if (!allowed_in_file(type)) {
      fail_v2(std::string(name) + " record not allowed here", at);
      break;
    }
    auto parsed = parse_compact_body(type, body, next.compact, &gaps);
    if (!parsed) {
      const std::uint64_t off = parsed.err().offset == error::k_no_offset ? 0 : parsed.err().offset;
      fail_v2(std::string(name) + ": " + parsed.err().message, at + 1 + varint_size(n) + off);
      break;
    }
    if (auto ok = next.validator.check(*parsed); !ok) {
      fail_v2(std::string(name) + ": " + ok.err().message, at);
      break;
    }
    next.account(*parsed);
    if (const auto* y = std::get_if<sync>(&*parsed); y && !y->state.empty()) {
      syncs.push_back({y->seq, y->frame, complete_v2_});
    }
    const auto flags = static_cast<std::uint16_t>((tf & k_compact_resent_bit) != 0 ? k_flag_resent : 0);
    out.push_back(record{flags, std::move(*parsed)});
    // The bytes of the record, less what its carried GAPs took (about 3 each), which are theirs.
    const std::uint64_t whole = 1 + varint_size(n) + n;
    const std::uint64_t per_gap = gaps.empty() ? 0 : std::min<std::uint64_t>(3, whole / (gaps.size() + 1));
    if (sizes_) sizes_->push_back(whole - per_gap * gaps.size());
    for (const auto& g : gaps) {
      if (auto ok = next.validator.check(g); !ok) {
        fail_v2(std::string("carried GAP: ") + ok.err().message, at);
        break;
      }
      next.account(g);
      out.push_back(record{flags, g});
      if (sizes_) sizes_->push_back(per_gap);
    }
    if (failure_) break;
  }
  if (failure_) {
    // A block whose records are invalid is not returned in part (§9.5): the records read stop
    // at the blocks before it, as complete_offset(), state() and position() do.
    out.erase(out.begin() + std::ptrdiff_t(first_out), out.end());
    if (sizes_) sizes_->resize(first_size);
    return 0;
  }
  res.records += out.size() - first_out;
  sync_points_.insert(sync_points_.end(), syncs.begin(), syncs.end());
  v2_ = std::move(next);
  complete_v2_ += size;
  v2_.size = complete_v2_;
  v2_.sync_points = sync_points_;
  return size;
}

feed_result recording_reader::feed_v2(std::span<const std::uint8_t> bytes, std::vector<record>& out) {
  feed_result res;
  // Finish a block left partial by the previous call, then decode straight from the input.
  if (!pending_.empty()) {
    pending_.insert(pending_.end(), bytes.begin(), bytes.end());
    std::size_t pos = 0;
    while (!failure_) {
      const std::size_t used = decode_block(std::span(pending_).subspan(pos), out, res);
      if (used == 0) break;
      pos += used;
    }
    if (!failure_) pending_.erase(pending_.begin(), pending_.begin() + std::ptrdiff_t(pos));
  } else {
    std::size_t pos = 0;
    while (!failure_) {
      const std::size_t used = decode_block(bytes.subspan(pos), out, res);
      if (used == 0) break;
      pos += used;
    }
    if (!failure_) pending_.assign(bytes.begin() + std::ptrdiff_t(pos), bytes.end());
  }
  if (failure_) {
    pending_.clear();
    pending_.shrink_to_fit();
    res.status = decode_status::error;
    res.failure = failure_;
  }
  return res;
}

const std::optional<error>& recording_reader::finish() {
  if (failure_ || version_ != 2 || pending_.empty()) return failure_;
  // The tail is a block cut short, or one whose length was damaged into running past the end;
  // then the blocks after it are still there, and the last of them ends the file.
  if (const auto at = block_ending_at_end(pending_)) {
    bool bad = false;
    const auto len = block_length(pending_, bad);
    fail_v2("block length " + (len ? std::to_string(len->first) : std::string("(incomplete)")) +
                " runs past the end of the file, yet a complete block ends the file at byte " +
                std::to_string(complete_v2_ + *at) + ": the length is damaged",
            complete_v2_);
    pending_.clear();
    pending_.shrink_to_fit();
  }
  return failure_;
}

std::uint64_t recording_reader::discarded_bytes() const {
  // total_ counts bytes fed after an error too, which the decoder never saw.
  return total_ - complete_offset();
}

std::uint64_t recording_reader::complete_offset() const {
  if (!header_done_) return 0;
  if (version_ == 2) return complete_v2_;
  return k_file_header_size + decoder_.complete_offset();
}

const session_validator& recording_reader::state() const {
  return version_ == 2 ? v2_.validator : decoder_.validator();
}

recording_position recording_reader::position() const {
  if (version_ == 2) return v2_;
  recording_position p;
  p.version = version_ == 0 ? k_recording_version : version_;
  p.validator = decoder_.validator();
  p.sync_points = sync_points_;
  p.size = complete_offset();
  return p;
}

recording_contents read_recording(std::span<const std::uint8_t> file) {
  recording_reader reader;
  recording_contents c;
  (void)reader.feed(file, c.records);
  (void)reader.finish();
  c.discarded_bytes = reader.discarded_bytes();
  c.failure = reader.failure();
  c.sync_points = reader.sync_points();
  return c;
}

}  // namespace knotstream::protocol
