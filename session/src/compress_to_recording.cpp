#include "knotstream/session/compress_to_recording.hpp"

#include "knotstream/core/frame.hpp"
#include "knotstream/protocol/recording.hpp"
#include "knotstream/protocol/record_decoder.hpp"

namespace knotstream::session {

result<recording_file> compress_to_recording(const trajectory& t, const pipeline_config& config,
                                             const source_identity& id, const protocol::recording_options& file) {
  auto pipeline = session_pipeline::create(config, id);
  if (!pipeline) return pipeline.err();
  std::vector<logged_record> out;
  const std::uint64_t base = t.first_frame > 0 ? static_cast<std::uint64_t>(t.first_frame) : 0;
  for (std::size_t i = 0; i < t.frames; ++i) {
    frame f = t.frame_at(i);
    f.counter = base + i;
    f.device_time_us = static_cast<std::uint64_t>(double(i) * 1e6 / t.rate_hz);
    pipeline->push(f, 0, out);
  }
  pipeline->finish(protocol::end_reason::source_ended, out);
  recording_file result;
  result.counters = pipeline->counters();
  if (file.version == 1) {
    // The session's own record bytes, as the daemon spools them.
    protocol::encode_file_header(result.bytes, 1);
    for (const auto& r : out) result.bytes.insert(result.bytes.end(), r.bytes->begin(), r.bytes->end());
    return result;
  }
  // Version 2: the same records, framed compactly (the pipeline makes each record once, in
  // version 1, for every client and the spool).
  protocol::record_decoder records_v1(protocol::decoder_options{.expect_preamble = false});
  protocol::recording_writer writer(file);
  writer.begin(result.bytes);
  std::vector<protocol::record> decoded;
  for (const auto& r : out) {
    decoded.clear();
    if (auto fed = records_v1.feed(*r.bytes, decoded); fed.failure)
      return make_error("session record: " + fed.failure->describe());
    for (const auto& rec : decoded) {
      if (auto ok = writer.append(rec.body, result.bytes, rec.flags); !ok) return ok.err();
    }
  }
  writer.flush(result.bytes);
  return result;
}

}  // namespace knotstream::session
