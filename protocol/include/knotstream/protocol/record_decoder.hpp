#pragma once
/// \file
/// record_decoder: incremental decoding of a byte stream into records (spec §3, §4, §6).

#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <vector>

#include "knotstream/core/result.hpp"
#include "knotstream/protocol/compact.hpp"
#include "knotstream/protocol/records.hpp"
#include "knotstream/protocol/session_validator.hpp"

namespace knotstream::protocol {

/// What a record_decoder expects and enforces.
struct decoder_options {
  /// Expect the 8-byte stream preamble first (false for the records of a recording file).
  bool expect_preamble = true;
  /// Largest accepted body length; checked before allocating (≤ k_max_body_length).
  std::uint32_t max_body_length = k_max_body_length;
  /// Apply the session rules of spec §6 (sequence numbers, epochs).
  bool validate_session = true;
  /// When set, a record whose type it rejects is an error (e.g. allowed_in_file for recordings,
  /// or a server accepting only client-to-server types). Checked after the CRC.
  bool (*accept_type)(std::uint16_t type) = nullptr;
  /// A client's decoder: after a WELCOME that names protocol version 2 or later, the records
  /// that follow are version 2 records (§9.7): compact bodies in their own framing.
  bool follow_welcome = false;
};

/// State of a decoder after feed().
enum class decode_status : std::uint8_t {
  need_more = 0,  ///< every byte consumed; a record may be partly buffered
  error = 1,      ///< the stream is invalid; the decoder stays in error
};

/// What feed() produced.
struct feed_result {
  decode_status status = decode_status::need_more;
  std::size_t records = 0;     ///< records appended to the output by this call
  std::optional<error> failure;  ///< set when status == error; offset is from the stream start
};

/// Incremental decoder: feed it bytes split anywhere; it returns every complete record.
///
/// Any split of the same input produces the same records, the same error and the same
/// buffered() count. Buffers at most one partial record (bounded by max_body_length + 12). After
/// an error it decodes nothing more: later bytes only count towards buffered() (the undecodable
/// tail). Not synchronised; never throws except std::bad_alloc.
class record_decoder {
 public:
  explicit record_decoder(decoder_options options = {});

  /// Consume `bytes`, appending complete records to `out` and, when `offsets` is given, the
  /// stream offset of each record's first byte to `*offsets`.
  feed_result feed(std::span<const std::uint8_t> bytes, std::vector<record>& out,
                   std::vector<std::uint64_t>* offsets = nullptr);

  /// Bytes received but not part of a complete record: the partial tail, or after an error
  /// everything from the last complete record on.
  [[nodiscard]] std::size_t buffered() const { return static_cast<std::size_t>(consumed_ - complete_); }
  /// Total bytes consumed, including the buffered tail.
  [[nodiscard]] std::uint64_t offset() const { return consumed_; }
  /// Stream offset of the first byte after the last complete record (or the preamble).
  [[nodiscard]] std::uint64_t complete_offset() const { return complete_; }
  /// True once an error occurred.
  [[nodiscard]] bool failed() const { return failure_.has_value(); }
  [[nodiscard]] const std::optional<error>& failure() const { return failure_; }
  /// Session rule state; replace it to continue a session across connections.
  [[nodiscard]] const session_validator& validator() const { return validator_; }
  void set_validator(const session_validator& v);
  /// The records from the next byte on are framed as version `v` (1, or 2: §9.7). A server calls
  /// this with the version it negotiated, once it has sent its WELCOME; a client's decoder does
  /// it itself with decoder_options::follow_welcome.
  void set_record_version(std::uint16_t v);
  [[nodiscard]] std::uint16_t record_version() const { return version_; }

 private:
  std::optional<std::size_t> unit_size(std::span<const std::uint8_t> data);
  std::size_t decode_units(std::span<const std::uint8_t> data, std::vector<record>& out,
                           std::size_t& produced);
  void decode_compact(std::span<const std::uint8_t> unit, std::vector<record>& out, std::size_t& produced);

  std::vector<std::uint64_t>* offsets_ = nullptr;  ///< during feed() only
  void fail(std::string message, std::uint64_t offset);

  decoder_options options_;
  session_validator validator_;
  std::uint16_t version_ = 1;
  compact_state compact_;  ///< version 2: what the records so far imply
  std::vector<gap> carried_;
  std::vector<std::uint8_t> pending_;  ///< a partial unit (preamble or record), never more
  std::uint64_t consumed_ = 0;         ///< stream bytes fed so far
  std::uint64_t complete_ = 0;         ///< stream offset after the last complete unit
  bool preamble_done_ = false;
  std::optional<error> failure_;
};

/// Check a complete 8-byte stream preamble; error says what is wrong.
result<void> check_preamble(std::span<const std::uint8_t> bytes);

}  // namespace knotstream::protocol
