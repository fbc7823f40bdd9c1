// libFuzzer target: the stream decoder on untrusted bytes (what a server reads from a client and
// a client from a server). Also checks that a split feed gives the same records as a whole one.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <span>
#include <vector>

#include "knotstream/protocol/encoder.hpp"
#include "knotstream/protocol/record_decoder.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace knotstream::protocol;
  const std::span<const std::uint8_t> input(data, size);
  // First byte picks the options, so the corpus exercises both the handshake-sized limit and
  // raw records without preamble.
  const std::uint8_t mode = size ? data[0] : 0;
  decoder_options options;
  options.expect_preamble = (mode & 1) == 0;
  options.validate_session = (mode & 2) == 0;
  options.max_body_length = (mode & 4) ? 65536 : k_max_body_length;
  // A WELCOME of version 2 switches to version 2 records, as in a client; with the cut field at
  // its largest (31) the input is version 2 records from the start (docs/protocol.md §9.7).
  options.follow_welcome = true;
  const bool compact_from_start = (mode >> 3) == 31;
  const auto bytes = size ? input.subspan(1) : input;

  record_decoder whole(options);
  if (compact_from_start) whole.set_record_version(2);
  std::vector<record> a;
  (void)whole.feed(bytes, a);

  record_decoder split(options);
  if (compact_from_start) split.set_record_version(2);
  std::vector<record> b;
  const std::size_t cut = bytes.empty() ? 0 : (mode >> 3) % (bytes.size() + 1);
  (void)split.feed(bytes.first(cut), b);
  (void)split.feed(bytes.subspan(cut), b);
  if (a != b || whole.failed() != split.failed() || whole.buffered() != split.buffered()) std::abort();

  // Whatever decoded must encode again and decode to the same thing.
  for (const auto& r : a) {
    auto again = encode_record(r.body, r.flags);
    if (!again.ok()) std::abort();
    record_decoder d({.expect_preamble = false, .validate_session = false});
    std::vector<record> c;
    (void)d.feed(*again, c);
    if (c.size() != 1 || !(c[0] == r)) std::abort();
  }
  return 0;
}
