#include "knotstream/session/sample_decoder.hpp"

#include <cmath>
#include <optional>

#include "knotstream/codec/run_sampler.hpp"
#include "knotstream/codec/knot_decoder.hpp"

namespace knotstream::session {

namespace proto = knotstream::protocol;

namespace {
/// The basis of segments up to 128 frames (258 KiB, longer ones are computed), built once and
/// shared, read-only, by every decoder of the process: per decoder, 32 clients' tables would
/// crowd each other out of the cache.
const codec::hermite_basis_rows& shared_basis() {
  static const codec::hermite_basis_rows rows(128, true);
  return rows;
}
}  // namespace

struct sample_decoder::impl {
  std::optional<codec::knot_decoder> decoder;
  std::vector<std::string> labels;
  std::vector<proto::channel_info> channels;  // the DESCRIPTOR's channel table (empty: markers)
  std::vector<double> unscale;                // per channel 2^-scale_exponent (empty: all 1)
  bool usable = false;                   // decoder state matches the stream
  std::optional<std::int64_t> next;      // next frame to emit
  std::int64_t latency = 0;              // codec max_latency_frames
  // Records speak of device frame numbers; the codec of frame indices from the descriptor's
  // first frame (docs/protocol.md, DESCRIPTOR.first_frame).
  std::int64_t origin = 0;

  [[nodiscard]] std::int64_t decoded_through() const { return decoder->decoded_through() + origin; }
  sample_decoder_stats stats;

  void emit_through(std::int64_t last, std::vector<decoded_frame>& out) {
    if (!decoder || !next) return;
    if (*next > last) return;
    const std::size_t channels = labels.size();
    const std::size_t first = out.size();
    const std::int64_t from = *next;
    for (; *next <= last; ++*next) {
      decoded_frame f;
      f.frame = static_cast<std::uint64_t>(*next);
      f.positions_mm.resize(channels);
      f.valid.resize(channels, 0);
      out.push_back(std::move(f));
      ++stats.frames;
    }
    // Channel by channel, each walking its runs once (decoder->sample per sample, searched).
    for (std::size_t c = 0; c < channels; ++c) {
      codec::run_sampler s(decoder->runs(c), &shared_basis());
      // A model output comes from the codec in units of its bound: back to its own (exact).
      const double k = unscale.empty() ? 1.0 : unscale[c];
      for (std::size_t i = first; i < out.size(); ++i) {
        if (auto p = s.at(from + std::int64_t(i - first) - origin)) {
          out[i].positions_mm[c] = k == 1.0 ? *p : vec3{p->x * k, p->y * k, p->z * k};
          out[i].valid[c] = 1;
        }
      }
    }
    // Bounded memory: runs that ended before the next frame are no longer needed.
    decoder->discard_before(*next - origin);
  }

  void flush(std::vector<decoded_frame>& out) {
    if (decoder) emit_through(decoded_through(), out);
  }

  // A session that stops without END (its daemon died: the next DESCRIPTOR is another session's;
  // or the records end) never made its last decoded frames final (docs/protocol.md §6.3): they
  // would be reconstructed from fewer knots than the session had. Counted, never emitted.
  std::optional<proto::session_id> session;
  bool ended = false;
  void drop_not_final() {
    if (!decoder || !next || ended) return;
    const std::int64_t through = decoded_through();
    if (through < *next) return;
    stats.frames_not_final += static_cast<std::uint64_t>(through - *next + 1);
    next = through + 1;
  }
};

sample_decoder::sample_decoder() : impl_(std::make_unique<impl>()) {}
sample_decoder::~sample_decoder() = default;
sample_decoder::sample_decoder(sample_decoder&&) noexcept = default;
sample_decoder& sample_decoder::operator=(sample_decoder&&) noexcept = default;

const std::vector<std::string>& sample_decoder::labels() const { return impl_->labels; }
const std::vector<proto::channel_info>& sample_decoder::channels() const { return impl_->channels; }
const sample_decoder_stats& sample_decoder::stats() const { return impl_->stats; }

void sample_decoder::finish(std::vector<decoded_frame>& out) {
  impl_->drop_not_final();
  impl_->flush(out);
}

result<void> sample_decoder::on_record(const proto::record& r, std::vector<decoded_frame>& out) {
  auto& s = *impl_;
  if (const auto* d = std::get_if<proto::descriptor>(&r.body)) {
    if (s.session != d->session) s.drop_not_final();
    s.session = d->session;
    s.ended = false;
    s.flush(out);
    auto created = codec::knot_decoder::create(d->codec_descriptor);
    if (!created) {
      s.decoder.reset();
      s.usable = false;
      return make_error("codec descriptor: " + created.err().describe());
    }
    s.decoder.emplace(std::move(*created));
    s.labels = d->labels;
    s.channels = d->channels;
    s.unscale.clear();
    for (const auto& ch : d->channels) s.unscale.push_back(std::ldexp(1.0, -ch.scale_exponent));
    s.latency = std::int64_t(s.decoder->descriptor().max_latency_frames);
    // A fresh decoder matches a fresh encoder: valid for a stream that starts here. A late
    // joiner gets a SKIP next, which waits for the SYNC.
    s.usable = true;
    s.origin = static_cast<std::int64_t>(d->first_frame);
    s.next = s.origin;
    return {};
  }
  if (std::holds_alternative<proto::skip>(r.body)) {
    s.flush(out);
    s.usable = false;
    return {};
  }
  if (const auto* y = std::get_if<proto::sync>(&r.body)) {
    if (!s.decoder) return {};
    // A bare sync point (version 2, spec §9.3): the state was left out because a reader of every
    // record before it has it already. It changes nothing for a decoder in step; one that is not
    // waits for a SYNC with a state.
    if (y->state.empty()) return {};
    const bool was_usable = s.usable;
    if (auto ok = s.decoder->apply_sync(y->state); !ok) {
      s.usable = false;
      return make_error("sync state: " + ok.err().describe());
    }
    s.usable = true;
    ++s.stats.syncs_applied;
    // A decoder that was in step keeps emitting where it was (frames before the SYNC may still
    // be waiting for their latency); one that was not starts at the SYNC's frame.
    const auto frame = static_cast<std::int64_t>(y->frame);
    if (!was_usable || !s.next) s.next = frame;
    return {};
  }
  if (const auto* k = std::get_if<proto::knots>(&r.body)) {
    if (!s.decoder || !s.usable) {
      ++s.stats.batches_unusable;
      return {};
    }
    auto knots = s.decoder->decode_batch(k->payload);
    if (!knots) {
      s.usable = false;
      return make_error("knots payload: " + knots.err().describe());
    }
    ++s.stats.batches;
    s.stats.knots += *knots;
    if (!s.next) s.next = static_cast<std::int64_t>(k->frame_begin);
    s.emit_through(s.decoded_through() - s.latency, out);
    return {};
  }
  if (std::holds_alternative<proto::end>(r.body)) {
    s.flush(out);
    s.ended = true;
  }
  return {};
}

}  // namespace knotstream::session
