#include "knotstream/session/compress_to_recording.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "knotstream/core/frame.hpp"
#include "knotstream/protocol/recording.hpp"

namespace knotstream::session {

result<recording_file> compress_to_recording(const trajectory& t, const pipeline_config& config,
                                             const source_identity& id, const protocol::recording_options& file) {
  // The pipeline makes each record in the one form the file takes: version 1, the session's own
  // record bytes (as the daemon spools them); version 2, the records for the recording writer.
  const bool version1 = file.version == 1;
  pipeline_config pc = config;
  pc.forms = record_forms{.version1 = version1, .version2 = false, .message = !version1};
  auto pipeline = session_pipeline::create(pc, id);
  if (!pipeline) return pipeline.err();
  recording_file file_out;
  protocol::recording_writer writer(file);
  if (version1) protocol::encode_file_header(file_out.bytes, 1);
  else writer.begin(file_out.bytes);
  std::vector<logged_record> out;
  // Appends the records made so far to the file.
  const auto write = [&]() -> result<void> {
    for (const auto& r : out) {
      if (version1) file_out.bytes.insert(file_out.bytes.end(), r.bytes->begin(), r.bytes->end());
      else if (auto ok = writer.append(*r.message, file_out.bytes); !ok) return ok;
    }
    out.clear();
    return {};
  };
  const std::uint64_t base = t.first_frame > 0 ? static_cast<std::uint64_t>(t.first_frame) : 0;
  // Analog numbers go in ANALOG records of a seek interval of frames each (10 s by default: a
  // reader that seeks needs a record from there on; zstd finds more in longer ones: on the corpus
  // 4.14x against 3.96x for 1 s), each after the records of its last frame; what id.analog
  // describes is t.analog (source_identity::of).
  if (!id.analog.channels.empty() && t.analog.stored.size() != t.frames * t.analog.samples_per_frame * t.analog.channel_count())
    return make_error("the analog data holds " + std::to_string(t.analog.stored.size()) + " numbers, not " +
                      std::to_string(t.frames) + " frames of " + std::to_string(t.analog.samples_per_frame) + " x " +
                      std::to_string(t.analog.channel_count()));
  auto analog = id.analog.channels.empty()
                    ? std::vector<protocol::analog>{}
                    : analog_records(t, base, static_cast<std::size_t>(std::llround(
                                                   t.rate_hz * double(config.seek_interval.count()) / 1000.0)));
  std::size_t next_analog = 0;
  for (std::size_t i = 0; i < t.frames; ++i) {
    frame f = t.frame_at(i);
    f.counter = base + i;
    f.device_time_us = static_cast<std::uint64_t>(double(i) * 1e6 / t.rate_hz);
    pipeline->push(f, 0, out);
    while (next_analog < analog.size() && analog[next_analog].frame_end <= base + i + 1) {
      auto& r = analog[next_analog++];
      pipeline->push_analog(r.frame_begin, r.frame_end, std::move(r.stored), out);
    }
    if (auto ok = write(); !ok) return ok.err();
  }
  pipeline->finish(protocol::end_reason::source_ended, out);
  if (auto ok = write(); !ok) return ok.err();
  if (!version1) writer.flush(file_out.bytes);
  file_out.counters = pipeline->counters();
  return file_out;
}

}  // namespace knotstream::session
