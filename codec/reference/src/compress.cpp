// Whole-recording helpers over the streaming codec.
#include <algorithm>
#include <cmath>

#include "knotstream/codec/compress.hpp"
#include "knotstream/codec/natural_spline.hpp"
#include "knotstream/codec/knot_decoder.hpp"
#include "natural_encoder.hpp"

namespace knotstream::codec {

result<encoded_stream> compress_trajectory(const trajectory& t, const compress_options& options) {
  if (options.mode != compress_mode::stream) return detail::compress_natural(t, options);
  encoder_config cfg = options.config;
  cfg.channel_count = std::uint32_t(t.marker_count());
  cfg.rate_hz = t.rate_hz;
  cfg.first_frame_number = t.first_frame;
  auto enc = stream_encoder::create(cfg);
  if (!enc) return enc.err();
  encoded_stream s;
  s.descriptor = serialize(enc->descriptor());
  std::vector<batch> out;
  auto take = [&] {
    for (auto& b : out) s.records.push_back({stream_record::kind::batch, std::move(b.payload), b.last_frame, b.knots});
    out.clear();
  };
  const std::size_t n = t.marker_count();
  std::vector<std::uint8_t> valid(n);
  for (std::size_t f = 0; f < t.frames; ++f) {
    if (options.sync_interval_frames != 0 && f != 0 && f % options.sync_interval_frames == 0) {
      s.records.push_back({stream_record::kind::sync, enc->sync_state(), std::int64_t(f) - 1, 0});
    }
    for (std::size_t m = 0; m < n; ++m) valid[m] = t.valid[t.index(f, m)];
    auto r = enc->push(std::int64_t(f), std::span<const vec3>(t.positions_mm.data() + f * n, n), valid, out);
    if (!r) return r.err();
    take();
  }
  enc->finish(out);
  take();
  s.stats = enc->stats();
  return s;
}

std::size_t encoded_bytes(const encoded_stream& s) {
  std::size_t n = s.descriptor.size();
  for (const auto& r : s.records) n += r.bytes.size();
  return n;
}

result<trajectory> decompress_stream(const encoded_stream& s, std::size_t frames,
                                     const std::vector<std::string>& labels) {
  auto dec = knot_decoder::create(s.descriptor);
  if (!dec) return dec.err();
  for (const auto& r : s.records) {
    if (r.type == stream_record::kind::sync) continue;  // a continuous decoder needs no sync points
    auto k = dec->decode_batch(r.bytes);
    if (!k) return k.err();
  }
  trajectory t;
  const auto& d = dec->descriptor();
  t.rate_hz = d.rate_hz;
  t.first_frame = d.first_frame_number;
  if (labels.size() == d.channel_count) {
    t.labels = labels;
  } else {
    for (std::uint32_t c = 0; c < d.channel_count; ++c) t.labels.push_back("M" + std::to_string(c));
  }
  t.resize(frames);
  // Hermite segments: the basis of each (length, offset) pair is computed once and reused by
  // every segment of that length (hermite_basis_rows: hermite_eval's own arithmetic, same bits).
  hermite_basis_rows rows(4096);
  const std::size_t stride = d.channel_count;  // t.index(f, c) = f * stride + c
  const auto nframes = std::int64_t(frames);
  for (std::size_t c = 0; c < d.channel_count; ++c) {
    vec3* const pos = t.positions_mm.data() + c;
    std::uint8_t* const val = t.valid.data() + c;
    for (const auto& run : dec->runs(c)) {
      // Segment by segment, exactly as evaluate_run does it (without its search).
      const auto& k = run.knots;
      const auto& M = run.moments_mm_per_frame2;
      for (std::size_t i = 0; i + 1 < k.size(); ++i) {
        const hermite_knot& a = k[i];
        const hermite_knot& b = k[i + 1];
        const std::int64_t f0 = std::max<std::int64_t>(a.frame, 0), f1 = std::min(b.frame, nframes);
        const hermite_basis* row = M.empty() ? rows.row(b.frame - a.frame) : nullptr;
        if (row) {
          hermite_fill_segment(a, b, row, f0, f1, pos, val, stride);
          continue;
        }
        for (std::int64_t f = f0; f < f1; ++f) {
          pos[std::size_t(f) * stride] =
              M.empty() ? hermite_eval(a, b, double(f - a.frame))
                        : natural_eval(a.frame, b.frame, a.position_mm, b.position_mm, M[i], M[i + 1], double(f));
          val[std::size_t(f) * stride] = 1;
        }
      }
      const std::int64_t f = k.back().frame;
      if (f >= 0 && std::size_t(f) < frames) {
        t.positions_mm[t.index(std::size_t(f), c)] = k.back().position_mm;
        t.valid[t.index(std::size_t(f), c)] = 1;
      }
    }
  }
  return t;
}

error_stats compare(const trajectory& original, const trajectory& decoded, double bound_mm) {
  error_stats e;
  double sum = 0;
  const std::size_t n = original.marker_count();
  for (std::size_t f = 0; f < original.frames; ++f) {
    for (std::size_t m = 0; m < n; ++m) {
      const std::size_t i = original.index(f, m);
      const bool ov = original.valid[i] != 0 && original.positions_mm[i].finite();
      const bool dv = f < decoded.frames && m < decoded.marker_count() && decoded.valid[decoded.index(f, m)] != 0;
      if (ov != dv) ++e.validity_mismatches;
      if (!ov) continue;
      ++e.samples;
      if (!dv) {
        ++e.violations;
        continue;
      }
      const double err = distance(original.positions_mm[i], decoded.positions_mm[decoded.index(f, m)]);
      if (!(err <= bound_mm)) ++e.violations;
      e.max_mm = std::max(e.max_mm, err);
      sum += err * err;
    }
  }
  e.rms_mm = e.samples ? std::sqrt(sum / double(e.samples)) : 0.0;
  return e;
}

}  // namespace knotstream::codec
