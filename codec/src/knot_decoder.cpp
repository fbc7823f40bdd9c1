// The stream decoder: parses batch headers, runs the shared grammar (stream_format.hpp) in
// decoding direction, and keeps the knots of every run for evaluation.
#include <algorithm>
#include <cmath>

#include "knotstream/codec/knot_decoder.hpp"
#include "natural_format.hpp"
#include "stream_format.hpp"

namespace knotstream::codec {

struct knot_decoder::impl {
  codec_descriptor d;
  double qp = 0, qv = 0;
  detail::round_divider divisor{1};
  detail::grammar_options grammar;
  std::vector<detail::channel_state> st;
  std::vector<std::vector<decoded_run>> runs;
  detail::models models;
  std::int64_t expected = 0;
  std::int64_t through = -1;
  std::vector<detail::event> evs;
  // Offline kinds: channels decoded so far and the recording's frame count (from the payloads).
  std::size_t natural_channels = 0;
  std::uint64_t natural_frames = 0;

  result<std::uint32_t> decode_natural(std::span<const std::uint8_t> in);

  void add_knot(std::size_t c, const detail::event& e) {
    runs[c].back().knots.push_back(detail::dequantise(e.frame, e.p, e.v, qp, qv));
  }
};

knot_decoder::knot_decoder(std::unique_ptr<impl> p) : impl_(std::move(p)) {}
knot_decoder::knot_decoder(knot_decoder&&) noexcept = default;
knot_decoder& knot_decoder::operator=(knot_decoder&&) noexcept = default;
knot_decoder::knot_decoder(const knot_decoder& o) : impl_(std::make_unique<impl>(*o.impl_)) {}
knot_decoder::~knot_decoder() = default;

result<knot_decoder> knot_decoder::create(std::span<const std::uint8_t> bytes) {
  auto d = parse_descriptor(bytes);
  if (!d) return d.err();
  return create(*d);
}

result<knot_decoder> knot_decoder::create(const codec_descriptor& d) {
  if (auto v = validate(d); !v) return v.err();
  auto p = std::make_unique<impl>();
  p->d = d;
  p->qp = d.position_step_mm;
  p->qv = d.tangent_step();
  p->divisor = detail::round_divider(d.tangent_divisor);
  p->grammar = detail::grammar_options::of(d.version);
  p->st.resize(d.channel_count);
  p->runs.resize(d.channel_count);
  return knot_decoder(std::move(p));
}

const codec_descriptor& knot_decoder::descriptor() const { return impl_->d; }

result<void> knot_decoder::apply_sync(std::span<const std::uint8_t> in) {
  impl& m = *impl_;
  if (is_natural(m.d.kind)) return make_error("sync point: offline kinds have none", 0);
  std::size_t pos = 0;
  if (in.empty() || in[0] != m.d.version) return make_error("sync point: version differs from the descriptor's", 0);
  pos = 1;
  std::uint64_t next = 0, count = 0;
  if (!detail::get_varint(in, pos, next) || next > (std::uint64_t(1) << 53))
    return make_error("sync point: bad frame index", pos);
  if (!detail::get_varint(in, pos, count) || count != m.st.size())
    return make_error("sync point: channel count differs from the descriptor", pos);
  std::vector<detail::channel_state> st(m.st.size());
  for (auto& s : st) {
    if (pos >= in.size()) return make_error("sync point: truncated", pos);
    const std::uint8_t flags = in[pos++];
    if (flags > 3 || flags == 1) return make_error("sync point: bad channel flags", pos - 1);
    s.in_run = (flags & 1) != 0;
    s.has_last = (flags & 2) != 0;
    if (!s.has_last) continue;
    if (pos >= in.size()) return make_error("sync point: truncated", pos);
    s.act_p = in[pos] & 0x0F;
    s.act_v = std::uint8_t(in[pos] >> 4);
    if (s.act_p >= detail::k_activity_classes || s.act_v >= detail::k_activity_classes)
      return make_error("sync point: bad activity classes", pos);
    ++pos;
    std::uint64_t back = 0, u = 0;
    if (!detail::get_varint(in, pos, back) || back < 1 || back > next)
      return make_error("sync point: bad knot frame", pos);
    s.last_frame = std::int64_t(next - back);
    for (auto& v : s.p) {
      if (!detail::get_varint(in, pos, u)) return make_error("sync point: truncated", pos);
      v = detail::unzigzag(u);
      if (detail::abs64(v) > detail::k_decoder_position_limit) return make_error("sync point: position out of range", pos);
    }
    for (auto& v : s.v) {
      if (!detail::get_varint(in, pos, u)) return make_error("sync point: truncated", pos);
      v = detail::unzigzag(u);
      if (detail::abs64(v) > detail::k_decoder_tangent_limit) return make_error("sync point: tangent out of range", pos);
    }
  }
  if (pos != in.size()) return make_error("sync point: trailing bytes", pos);
  for (std::size_t c = 0; c < st.size(); ++c) {
    auto& rs = m.runs[c];
    const auto& s = st[c];
    if (s.in_run) {
      const hermite_knot k = detail::dequantise(s.last_frame, s.p, s.v, m.qp, m.qv);
      const bool continues = !rs.empty() && !rs.back().closed && rs.back().knots.back().frame == k.frame;
      if (!continues) {
        if (!rs.empty()) rs.back().closed = true;
        rs.push_back({{k}, false, {}});
      }
    } else if (!rs.empty()) {
      rs.back().closed = true;
    }
  }
  m.st = std::move(st);
  m.models = detail::models{};
  m.expected = std::int64_t(next);
  m.through = std::max(m.through, std::int64_t(next) - 1);
  return {};
}

result<std::uint32_t> knot_decoder::impl::decode_natural(std::span<const std::uint8_t> in) {
  std::size_t pos = 0;
  std::uint64_t frames = 0, first = 0, count = 0;
  if (!detail::get_varint(in, pos, frames) || frames < 1 || frames > detail::k_natural_max_frames)
    return make_error("offline payload: bad frame count", 0);
  if (natural_channels != 0 && frames != natural_frames)
    return make_error("offline payload: frame count differs from the previous payload's", 0);
  const std::size_t at = pos;
  if (!detail::get_varint(in, pos, first) || first != natural_channels)
    return make_error("offline payload: channels out of order", at);
  if (!detail::get_varint(in, pos, count) || count < 1 || count > st.size() - natural_channels)
    return make_error("offline payload: bad channel count", pos);
  const bool sync_kind = d.kind == spline_kind::natural_cubic_sync;
  detail::rc_decoder rc(in.subspan(pos));
  detail::natural_models nm;
  std::size_t budget = detail::k_natural_knots_base + detail::k_natural_knots_per_byte * in.size();
  std::vector<std::int64_t> keys;
  if (sync_kind && !detail::code_keys(rc, nm, frames, keys, budget))
    return make_error("offline payload: malformed key frames", pos);
  std::uint32_t knots = 0;
  std::vector<detail::natural_run> nr;
  for (std::size_t c = natural_channels; c < natural_channels + count; ++c) {
    nr.clear();
    if (!detail::code_natural_channel(rc, nm, sync_kind, keys, frames, nr, budget))
      return make_error("offline payload: malformed runs for channel " + std::to_string(c), pos);
    for (const auto& r : nr) {
      runs[c].push_back(detail::make_natural_run(r, qp));
      knots += std::uint32_t(r.frames.size());
    }
  }
  natural_frames = frames;
  natural_channels += std::size_t(count);
  if (natural_channels == st.size()) {
    through = std::int64_t(frames) - 1;
    expected = std::int64_t(frames);
  }
  return knots;
}

result<std::uint32_t> knot_decoder::decode_batch(std::span<const std::uint8_t> in) {
  impl& m = *impl_;
  if (is_natural(m.d.kind)) {
    if (m.natural_channels == m.st.size()) return make_error("offline payload after the last channel", 0);
    return m.decode_natural(in);
  }
  std::size_t pos = 0;
  std::uint64_t delta = 0, head = 0;
  if (!detail::get_varint(in, pos, delta) || delta > (std::uint64_t(1) << 52))
    return make_error("batch: bad frame offset", 0);
  if (!detail::get_varint(in, pos, head)) return make_error("batch: truncated header", pos);
  const std::uint64_t frames = head >> 1;
  if (frames > m.d.batch_frames) return make_error("batch: longer than the descriptor allows", pos);
  const std::int64_t first = m.expected + std::int64_t(delta);
  const std::int64_t last = first + std::int64_t(frames) - 1;
  if (last > (std::int64_t(1) << 53)) return make_error("batch: frame index out of range", 0);
  if (head & 1) {
    m.models = detail::models{};
    for (auto& s : m.st) s.anchor = s.p;
  }
  detail::rc_decoder rc(in.subspan(pos));
  const std::size_t max_events = std::size_t(frames) + 2 * std::size_t(m.d.max_latency_frames) + 8;
  std::uint32_t knots = 0;
  for (std::size_t c = 0; c < m.st.size(); ++c) {
    m.evs.clear();
    if (!detail::code_channel(rc, m.models, m.grammar, m.st[c], first, last, m.divisor, m.evs, max_events))
      return make_error("batch: malformed events for channel " + std::to_string(c), pos);
    auto& rs = m.runs[c];
    for (const auto& e : m.evs) {
      switch (e.kind) {
        case detail::event_kind::start:
          if (!rs.empty()) rs.back().closed = true;
          rs.push_back({});
          m.add_knot(c, e);
          ++knots;
          break;
        case detail::event_kind::knot:
          if (rs.empty() || rs.back().closed) return make_error("batch: knot outside a run", pos);
          m.add_knot(c, e);
          ++knots;
          break;
        case detail::event_kind::end:
          if (!rs.empty()) rs.back().closed = true;
          break;
      }
    }
  }
  m.expected = last + 1;
  m.through = std::max(m.through, last);
  return knots;
}

namespace {
// The run of `rs` containing frame time t (binary search on run starts).
const decoded_run* find_run(std::span<const decoded_run> rs, double t) {
  auto it = std::upper_bound(rs.begin(), rs.end(), t,
                             [](double x, const decoded_run& r) { return x < double(r.knots.front().frame); });
  if (it == rs.begin()) return nullptr;
  --it;
  if (t > double(it->knots.back().frame)) return nullptr;
  return &*it;
}
}  // namespace

vec3 evaluate_run(const decoded_run& r, double t) {
  const auto& k = r.knots;
  if (k.size() == 1) return k[0].position_mm;
  auto it = std::upper_bound(k.begin(), k.end(), t, [](double x, const hermite_knot& n) { return x < double(n.frame); });
  if (it == k.end()) return k.back().position_mm;
  const auto& b = *it;
  const auto& a = *(it - 1);
  if (!r.moments_mm_per_frame2.empty()) {
    const auto i = std::size_t(it - k.begin());
    return natural_eval(a.frame, b.frame, a.position_mm, b.position_mm, r.moments_mm_per_frame2[i - 1],
                        r.moments_mm_per_frame2[i], t);
  }
  return hermite_eval(a, b, t - double(a.frame));
}

std::optional<vec3> knot_decoder::sample(std::size_t channel, std::int64_t frame) const {
  if (channel >= impl_->runs.size()) return std::nullopt;
  const decoded_run* r = find_run(impl_->runs[channel], double(frame));
  if (!r) return std::nullopt;
  return evaluate_run(*r, double(frame));
}

std::optional<vec3> knot_decoder::evaluate(std::size_t channel, double t) const {
  if (channel >= impl_->runs.size() || !std::isfinite(t)) return std::nullopt;
  const decoded_run* r = find_run(impl_->runs[channel], t);
  if (!r) return std::nullopt;
  return evaluate_run(*r, t);
}

std::int64_t knot_decoder::decoded_through() const { return impl_->through; }

std::int64_t knot_decoder::covered_through(std::size_t channel) const {
  const impl& m = *impl_;
  if (channel >= m.st.size()) return -1;
  if (m.st[channel].in_run) return m.st[channel].last_frame;
  return m.through;
}

std::span<const decoded_run> knot_decoder::runs(std::size_t channel) const {
  if (channel >= impl_->runs.size()) return {};
  return impl_->runs[channel];
}

void knot_decoder::discard_before(std::int64_t frame) {
  for (auto& rs : impl_->runs) {
    std::size_t n = 0;
    while (n < rs.size() && rs[n].closed && rs[n].knots.back().frame < frame) ++n;
    rs.erase(rs.begin(), rs.begin() + std::ptrdiff_t(n));
    // A marker seen for the whole session has one run that only grows: keep its knots from the
    // last one at or before `frame` (the segment holding `frame` starts there). Hermite runs
    // only: a natural run's moments belong to all its knots.
    for (auto& r : rs) {
      if (!r.moments_mm_per_frame2.empty() || r.knots.size() < 3) continue;
      const auto after = std::upper_bound(r.knots.begin(), r.knots.end(), frame,
                                          [](std::int64_t x, const hermite_knot& k) { return x < k.frame; });
      if (after - r.knots.begin() >= 2) r.knots.erase(r.knots.begin(), after - 1);
    }
  }
}

}  // namespace knotstream::codec
