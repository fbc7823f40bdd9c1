#include "knotstream/session/compress_to_recording.hpp"

#include "knotstream/core/frame.hpp"
#include "knotstream/protocol/recording.hpp"

namespace knotstream::session {

result<recording_file> compress_to_recording(const trajectory& t, const pipeline_config& config,
                                             const source_identity& id) {
  auto pipeline = session_pipeline::create(config, id);
  if (!pipeline) return pipeline.err();
  recording_file file;
  protocol::encode_file_header(file.bytes);
  std::vector<logged_record> out;
  const std::uint64_t base = t.first_frame > 0 ? static_cast<std::uint64_t>(t.first_frame) : 0;
  for (std::size_t i = 0; i < t.frames; ++i) {
    frame f = t.frame_at(i);
    f.counter = base + i;
    f.device_time_us = static_cast<std::uint64_t>(double(i) * 1e6 / t.rate_hz);
    pipeline->push(f, 0, out);
  }
  pipeline->finish(protocol::end_reason::source_ended, out);
  for (const auto& r : out) file.bytes.insert(file.bytes.end(), r.bytes->begin(), r.bytes->end());
  file.counters = pipeline->counters();
  return file;
}

}  // namespace knotstream::session
