#include "knotstream/protocol/record_decoder.hpp"

#include <algorithm>

#include "bytes_io.hpp"
#include "knotstream/protocol/body_parser.hpp"
#include "knotstream/protocol/crc32c.hpp"

namespace knotstream::protocol {

using detail::load_le;

result<void> check_preamble(std::span<const std::uint8_t> b) {
  if (b.size() < k_preamble_size) return make_error("stream preamble too short", b.size());
  if (b[0] != 0x4B || b[1] != 0x4E || b[2] != 0x53 || b[3] != 0x54)
    return make_error("not a knotstream stream (bad magic)", 0);
  if (load_le(b.data() + 4, 2) != k_framing_version) return make_error("unsupported framing version", 4);
  return {};
}

record_decoder::record_decoder(decoder_options options) : options_(options) {
  options_.max_body_length = std::min(options_.max_body_length, k_max_body_length);
  preamble_done_ = !options_.expect_preamble;
}

void record_decoder::fail(std::string message, std::uint64_t offset) {
  failure_ = make_error(std::move(message), offset);
}

// Size of the next unit once it is known (8 for the preamble; 12 + length for a record whose
// header is complete), nullopt while the header is incomplete or after an oversize length.
std::optional<std::size_t> record_decoder::unit_size(std::span<const std::uint8_t> data) {
  if (!preamble_done_) return k_preamble_size;
  std::uint64_t length = 0;
  std::size_t header = k_header_size;
  if (version_ >= 2) {
    // type_flags, then the body length as a varint (§9.7).
    header = 1;
    for (int shift = 0;; shift += 7) {
      if (data.size() <= header) return std::nullopt;
      const std::uint8_t b = data[header++];
      length |= std::uint64_t(b & 0x7F) << shift;
      if ((b & 0x80) == 0) {
        if (b == 0 && shift > 0) {
          fail("malformed record length", complete_ + 1);
          return std::nullopt;
        }
        break;
      }
      if (shift >= 28) {  // a length needs at most 4 bytes (≤ 16 MiB)
        fail("malformed record length", complete_ + 1);
        return std::nullopt;
      }
    }
  } else {
    if (data.size() < k_header_size) return std::nullopt;
    length = load_le(data.data() + 4, 4);
  }
  // The limit is enforced here, before the body is waited for or buffered.
  if (length > options_.max_body_length) {
    fail("record length " + std::to_string(length) + " exceeds the limit of " +
             std::to_string(options_.max_body_length),
         complete_ + 4);
    return std::nullopt;
  }
  return header + static_cast<std::size_t>(length) + k_crc_size;
}

void record_decoder::set_validator(const session_validator& v) {
  validator_ = v;
  compact_ = compact_state_of(v);
}

void record_decoder::set_record_version(std::uint16_t v) {
  version_ = v;
  compact_ = compact_state_of(validator_);
}

std::size_t record_decoder::decode_units(std::span<const std::uint8_t> data, std::vector<record>& out,
                                         std::size_t& produced) {
  std::size_t pos = 0;
  while (!failed()) {
    const auto rest = data.subspan(pos);
    const auto size = unit_size(rest);
    if (!size || rest.size() < *size) break;
    const auto unit = rest.first(*size);
    if (!preamble_done_) {
      if (auto ok = check_preamble(unit); !ok) {
        fail(ok.err().message, complete_ + ok.err().offset);
        break;
      }
      preamble_done_ = true;
    } else if (version_ >= 2) {
      decode_compact(unit, out, produced);
    } else {
      const auto type = static_cast<std::uint16_t>(load_le(unit.data(), 2));
      const auto flags = static_cast<std::uint16_t>(load_le(unit.data() + 2, 2));
      const auto body = unit.subspan(k_header_size, *size - k_header_size - k_crc_size);
      const auto stored = static_cast<std::uint32_t>(load_le(unit.data() + *size - k_crc_size, 4));
      if (crc32c(unit.first(*size - k_crc_size)) != stored) {
        fail("record CRC-32C mismatch", complete_ + *size - k_crc_size);
        break;
      }
      if (options_.accept_type && !options_.accept_type(type)) {
        fail(std::string(to_string(static_cast<record_type>(type))) + " record not allowed here", complete_);
        break;
      }
      auto parsed = parse_body(type, body);
      if (!parsed) {
        const std::uint64_t at = parsed.err().offset == error::k_no_offset ? 0 : parsed.err().offset;
        fail(std::string(to_string(static_cast<record_type>(type))) + ": " + parsed.err().message,
             complete_ + k_header_size + at);
        break;
      }
      if (options_.validate_session) {
        if (auto ok = validator_.check(*parsed); !ok) {
          fail(std::string(to_string(static_cast<record_type>(type))) + ": " + ok.err().message, complete_);
          break;
        }
      }
      if (options_.follow_welcome) {
        if (const auto* w = std::get_if<welcome>(&*parsed); w && w->version >= 2) set_record_version(2);
      }
      out.push_back(record{flags, std::move(*parsed)});
      if (offsets_) offsets_->push_back(complete_);
      ++produced;
    }
    if (failed()) break;
    complete_ += *size;
    pos += *size;
  }
  return pos;
}

// One version 2 record (§9.7): type_flags, varint length, compact body, CRC-32C of the rest.
void record_decoder::decode_compact(std::span<const std::uint8_t> unit, std::vector<record>& out,
                                    std::size_t& produced) {
  const std::size_t size = unit.size();
  const auto stored = static_cast<std::uint32_t>(load_le(unit.data() + size - k_crc_size, 4));
  if (crc32c(unit.first(size - k_crc_size)) != stored) {
    fail("record CRC-32C mismatch", complete_ + size - k_crc_size);
    return;
  }
  std::size_t header = 1;
  while (unit[header] & 0x80) ++header;
  ++header;
  const std::uint16_t type = unit[0] & k_max_compact_type;
  const auto flags = static_cast<std::uint16_t>((unit[0] & k_compact_resent_bit) != 0 ? k_flag_resent : 0);
  const char* name = to_string(static_cast<record_type>(type));
  if (options_.accept_type && !options_.accept_type(type)) {
    fail(std::string(name) + " record not allowed here", complete_);
    return;
  }
  const auto body = unit.subspan(header, size - header - k_crc_size);
  auto parsed = parse_compact_body(type, body, compact_, &carried_);
  if (!parsed) {
    const std::uint64_t at = parsed.err().offset == error::k_no_offset ? 0 : parsed.err().offset;
    fail(std::string(name) + ": " + parsed.err().message, complete_ + header + at);
    return;
  }
  if (options_.validate_session) {
    session_validator next = validator_;
    if (auto ok = next.check(*parsed); !ok) {
      fail(std::string(name) + ": " + ok.err().message, complete_);
      return;
    }
    for (const auto& g : carried_) {
      if (auto ok = next.check(g); !ok) {
        fail(std::string("carried GAP: ") + ok.err().message, complete_);
        return;
      }
    }
    validator_ = std::move(next);
  }
  compact_.account(*parsed);
  out.push_back(record{flags, std::move(*parsed)});
  if (offsets_) offsets_->push_back(complete_);
  ++produced;
  for (const auto& g : carried_) {
    compact_.account(g);
    out.push_back(record{flags, g});
    if (offsets_) offsets_->push_back(complete_);
    ++produced;
  }
}

feed_result record_decoder::feed(std::span<const std::uint8_t> bytes, std::vector<record>& out,
                                 std::vector<std::uint64_t>* offsets) {
  feed_result res;
  offsets_ = offsets;
  // Bytes after an error are counted (as part of the undecodable tail) but not looked at, so
  // buffered() is the same however the input was split.
  consumed_ += bytes.size();
  if (failed()) {
    res.status = decode_status::error;
    res.failure = failure_;
    offsets_ = nullptr;
    return res;
  }
  std::size_t pos = 0;

  // First complete a unit left partial by the previous call, copying only its missing bytes.
  while (!pending_.empty() && !failed()) {
    const auto size = unit_size(pending_);
    // While the header is incomplete: its version 1 size, or one more byte of a varint length.
    const std::size_t want = size ? *size : (version_ >= 2 ? pending_.size() + 1 : k_header_size);
    if (failed()) break;
    const std::size_t take = std::min(want - pending_.size(), bytes.size() - pos);
    pending_.insert(pending_.end(), bytes.begin() + std::ptrdiff_t(pos), bytes.begin() + std::ptrdiff_t(pos + take));
    pos += take;
    if (pending_.size() < want) break;  // out of input
    if (!size) continue;                // the header just completed: learn the full size
    const std::size_t used = decode_units(pending_, out, res.records);
    if (!failed() && used != pending_.size()) fail("internal: partial unit not consumed", complete_);
    pending_.clear();
  }

  // Then decode straight from the caller's bytes; keep only the incomplete tail.
  if (pending_.empty() && !failed()) {
    const auto rest = bytes.subspan(pos);
    const std::size_t used = decode_units(rest, out, res.records);
    if (!failed()) pending_.assign(rest.begin() + std::ptrdiff_t(used), rest.end());
  }

  if (failed()) {
    pending_.clear();
    pending_.shrink_to_fit();
    res.status = decode_status::error;
    res.failure = failure_;
  }
  offsets_ = nullptr;
  return res;
}

}  // namespace knotstream::protocol
