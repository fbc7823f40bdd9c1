// libFuzzer target: the recording reader on untrusted file bytes, whole and in chunks.
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <span>
#include <vector>

#include "knotstream/protocol/recording.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace knotstream::protocol;
  const std::span<const std::uint8_t> input(data, size);
  const auto whole = read_recording(input);
  if (whole.discarded_bytes > size) std::abort();

  recording_reader reader;
  std::vector<record> chunked;
  for (std::size_t at = 0; at < size; at += 7) (void)reader.feed(input.subspan(at, std::min<std::size_t>(7, size - at)), chunked);
  (void)reader.finish();
  if (chunked != whole.records || reader.discarded_bytes() != whole.discarded_bytes ||
      reader.failure().has_value() != whole.failure.has_value())
    std::abort();
  // Everything before the discarded tail is the complete part.
  if (reader.complete_offset() + reader.discarded_bytes() != size && reader.header_ok()) std::abort();
  return 0;
}
