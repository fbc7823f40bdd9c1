#include "recording_io.hpp"

#include <limits>
#include <variant>

#include "command.hpp"
#include "knotstream/client/recording_file.hpp"
#include "knotstream/client/sample_decoder.hpp"
#include "knotstream/core/frame.hpp"

namespace knotstream::tools {

decoded_recording read_recording_as_trajectory(const std::filesystem::path& path) {
  decoded_recording out;
  client::sample_decoder decoder;
  std::vector<client::decoded_frame> frames;
  std::optional<protocol::descriptor> desc;
  std::optional<error> codec_error;
  auto summary = client::read_recording_file(path, [&](const protocol::record& r) {
    if (const auto* d = std::get_if<protocol::descriptor>(&r.body); d != nullptr && !desc) desc = *d;
    if (const auto* s = std::get_if<protocol::skip>(&r.body)) out.skipped_records += s->seq_end - s->seq_begin;
    if (const auto* d = std::get_if<protocol::drop>(&r.body)) out.dropped_frames += d->frame_end - d->frame_begin;
    if (auto res = decoder.on_record(r, frames); !res && !codec_error) codec_error = res.err();
  });
  if (!summary) throw command_error(summary.err().describe());
  if (summary->corruption) {
    throw command_error(path.string() + ": corrupt after byte " + std::to_string(summary->complete_size) +
                        ": " + summary->corruption->describe());
  }
  if (codec_error) throw command_error(path.string() + ": " + codec_error->describe());
  if (!desc) throw command_error(path.string() + ": no DESCRIPTOR record: not a session recording");
  decoder.finish(frames);
  out.records = summary->records;
  out.discarded_bytes = summary->discarded_bytes;

  out.error_bound_mm = desc->error_bound_mm;
  auto& t = out.trajectory;
  t.labels = desc->labels;
  t.rate_hz = desc->rate_hz;
  t.first_frame = static_cast<std::int64_t>(desc->first_frame);
  std::uint64_t last = desc->first_frame;
  for (const auto& f : frames) last = std::max(last, f.frame + 1);
  t.resize(static_cast<std::size_t>(last - desc->first_frame));
  for (const auto& f : frames) {
    if (f.frame < desc->first_frame) continue;
    const std::size_t row = static_cast<std::size_t>(f.frame - desc->first_frame);
    for (std::size_t m = 0; m < t.marker_count() && m < f.valid.size(); ++m) {
      if (!f.valid[m]) continue;
      t.positions_mm[t.index(row, m)] = f.positions_mm[m];
      t.valid[t.index(row, m)] = 1;
    }
  }
  return out;
}

}  // namespace knotstream::tools
