// The offline and sync file formats: the greedy (or the sync baseline) on the grid, the proof of
// the bound through the decoder's own run construction and evaluation, then the payloads.
#include "natural_encoder.hpp"

#include <cmath>

#include "knotstream/codec/offline.hpp"
#include "natural_format.hpp"
#include "tuning.hpp"

namespace knotstream::codec::detail {
namespace {

// A payload is closed after the channel that takes it past this size (the protocol's record
// body limit is 16 MiB; most recordings fit in one payload).
constexpr std::size_t k_payload_soft_limit = std::size_t(4) << 20;

}  // namespace

result<encoded_stream> compress_natural(const trajectory& t, const compress_options& options) {
  const double bound = options.config.error_bound_mm;
  const bool sync_kind = options.mode == compress_mode::sync;
  codec_descriptor d;
  d.kind = sync_kind ? spline_kind::natural_cubic_sync : spline_kind::natural_cubic_offline;
  d.error_bound_mm = bound;
  d.position_step_mm = bound * (sync_kind ? k_sync_step_factor : k_natural_step_factor);
  d.tangent_divisor = 1;
  d.rate_hz = t.rate_hz;
  d.channel_count = std::uint32_t(t.marker_count());
  d.max_latency_frames = 0;
  d.batch_frames = 1;
  d.first_frame_number = t.first_frame;
  if (auto v = validate(d); !v) return v.err();
  if (t.frames < 1 || std::uint64_t(t.frames) > k_natural_max_frames)
    return make_error("offline modes need 1 to 2^28 frames");
  const double qp = d.position_step_mm;

  std::vector<offline_run> runs;
  std::vector<std::int64_t> keys;
  if (sync_kind) {
    auto r = resample_sync(t, bound, qp);
    runs = std::move(r.runs);
    keys = std::move(r.key_frames);
  } else {
    runs = std::move(resample_offline(t, bound, qp).runs);
  }

  encoded_stream s;
  s.descriptor = serialize(d);
  encoder_stats& st = s.stats;
  st.frames = t.frames;
  // Grid values, then the proof: every valid sample of every run through the decoder's run and
  // evaluation (make_natural_run, evaluate_run), quantisation included.
  std::vector<std::vector<natural_run>> by_channel(t.marker_count());
  for (const auto& r : runs) {
    natural_run nr;
    nr.frames = r.knot_frames;
    for (auto f : r.knot_frames) {
      const vec3& p = t.at(std::size_t(f), r.channel);
      nr.values.push_back({std::int64_t(std::nearbyint(p.x / qp)), std::int64_t(std::nearbyint(p.y / qp)),
                           std::int64_t(std::nearbyint(p.z / qp))});
    }
    const decoded_run dr = make_natural_run(nr, qp);
    for (std::int64_t f = r.knot_frames.front(); f <= r.knot_frames.back(); ++f) {
      const double e = distance(evaluate_run(dr, double(f)), t.at(std::size_t(f), r.channel));
      if (!(e <= bound)) return make_error("internal: offline knots exceed the bound at frame " + std::to_string(f));
      st.max_error_mm = std::max(st.max_error_mm, e);
    }
    st.valid_samples += std::uint64_t(r.knot_frames.back() - r.knot_frames.front() + 1);
    st.knots += r.knot_frames.size();
    ++st.runs;
    by_channel[r.channel].push_back(std::move(nr));
  }
  for (std::size_t c = 0; c < t.marker_count(); ++c)
    for (std::size_t f = 0; f < t.frames; ++f)
      if (t.is_valid(f, c) && t.at(f, c).finite()) ++st.out_of_range;
  st.out_of_range -= st.valid_samples;  // finite valid samples that no run took: beyond the grid

  const std::size_t n = t.marker_count();
  for (std::size_t c0 = 0; c0 < n;) {
    std::vector<std::uint8_t> pl;
    // The channel count is known only when the payload closes: code the channels into a body
    // first, then prepend the header.
    std::vector<std::uint8_t> body;
    rc_encoder rc(body);
    natural_models nm;
    std::size_t budget = ~std::size_t(0);
    if (sync_kind) {
      (void)code_keys(rc, nm, t.frames, keys, budget);
    }
    std::size_t c = c0;
    std::uint32_t knots = 0;
    for (; c < n; ++c) {
      (void)code_natural_channel(rc, nm, sync_kind, keys, t.frames, by_channel[c], budget);
      for (const auto& r : by_channel[c]) knots += std::uint32_t(r.frames.size());
      if (body.size() > k_payload_soft_limit) {
        ++c;
        break;
      }
    }
    rc.finish();
    put_varint(pl, t.frames);
    put_varint(pl, c0);
    put_varint(pl, c - c0);
    pl.insert(pl.end(), body.begin(), body.end());
    st.payload_bytes += pl.size();
    ++st.batches;
    s.records.push_back({stream_record::kind::batch, std::move(pl), std::int64_t(t.frames) - 1, knots});
    c0 = c;
  }
  return s;
}

}  // namespace knotstream::codec::detail
