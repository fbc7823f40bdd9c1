#include "knotstream/session/session_pipeline.hpp"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <optional>
#include <span>
#include <sstream>

#include "knotstream/codec/stream_encoder.hpp"
#include "knotstream/protocol/compact.hpp"
#include "knotstream/protocol/encoder.hpp"

namespace knotstream::session {
namespace {

std::string clip(std::string s, std::size_t n) {
  if (s.size() > n) s.resize(n);
  return s;
}

std::string fmt_quantity(const quantity& q) {
  std::ostringstream o;
  o << q.value;
  if (!q.unit.empty()) o << ' ' << q.unit;
  return o.str();
}

}  // namespace

result<std::vector<protocol::channel_info>> channel_table(const pipeline_config& cfg, const source_identity& id) {
  if (!id.kinds.empty() && id.kinds.size() != id.labels.size())
    return make_error("the source gives " + std::to_string(id.kinds.size()) + " channel kinds for " +
                      std::to_string(id.labels.size()) + " channels");
  if (!id.units.empty() && id.units.size() != id.labels.size())
    return make_error("the source gives " + std::to_string(id.units.size()) + " channel units for " +
                      std::to_string(id.labels.size()) + " channels");
  const bool any = std::any_of(id.kinds.begin(), id.kinds.end(), [](channel_kind k) { return is_model_output(k); });
  if (!any) return std::vector<protocol::channel_info>{};
  const double e_codec = cfg.error_bound_mm;
  std::vector<protocol::channel_info> table(id.labels.size());
  for (std::size_t c = 0; c < table.size(); ++c) {
    auto& ch = table[c];
    ch.kind = id.kinds[c];
    if (!is_model_output(ch.kind)) {
      ch.error_bound = e_codec;
      continue;
    }
    ch.unit = clip(id.units.empty() ? std::string() : id.units[c], 255);
    const quantity* q = cfg.model_bounds.of(ch.kind);
    const std::string kind(to_string(ch.kind));
    const auto b = q ? in_unit(*q, ch.unit) : std::nullopt;
    if (!b) {
      return make_error("channel '" + id.labels[c] + "' is " + (kind == "angle" ? "an " : "a ") + kind + " in '" +
                        ch.unit + "': the " + kind + " bound (" + (q ? fmt_quantity(*q) : std::string("none")) +
                        ") is not in a unit that converts to it; give the " + kind + " bound in '" + ch.unit + "'");
    }
    if (!(*b > 0) || !std::isfinite(*b)) {
      return make_error("the " + kind + " bound must be above 0 (channel '" + id.labels[c] + "')");
    }
    // The smallest e with e_codec × 2^-e ≤ b: exact scaling by a power of two.
    int e = static_cast<int>(std::ceil(std::log2(e_codec / *b)));
    while (e < 64 && std::ldexp(e_codec, -e) > *b) ++e;
    while (e > -64 && std::ldexp(e_codec, -(e - 1)) <= *b) --e;
    if (e > 64 || e < -64 || std::ldexp(e_codec, -e) > *b) {
      return make_error("the " + kind + " bound of channel '" + id.labels[c] + "' is too far from the marker bound");
    }
    ch.error_bound = *b;
    ch.scale_exponent = static_cast<std::int8_t>(e);
  }
  return table;
}

std::vector<protocol::analog> analog_records(const trajectory& t, std::uint64_t first_frame,
                                             std::size_t frames_per_record) {
  std::vector<protocol::analog> out;
  const auto& a = t.analog;
  const std::size_t per_frame = std::size_t(a.samples_per_frame) * a.channel_count();
  if (per_frame == 0 || a.stored.size() != t.frames * per_frame) return out;
  // At most 2 Mi numbers a record (8 MiB as float32, well inside a record's 16 MiB body).
  constexpr std::size_t k_max_values = std::size_t{1} << 21;
  frames_per_record = std::clamp<std::size_t>(frames_per_record, 1, std::max<std::size_t>(1, k_max_values / per_frame));
  for (std::size_t from = 0; from < t.frames; from += frames_per_record) {
    const std::size_t to = std::min(t.frames, from + frames_per_record);
    protocol::analog r;
    r.frame_begin = first_frame + from;
    r.frame_end = first_frame + to;
    r.channel_count = static_cast<std::uint16_t>(a.channel_count());
    r.stored.assign(a.stored.begin() + static_cast<std::ptrdiff_t>(from * per_frame),
                    a.stored.begin() + static_cast<std::ptrdiff_t>(to * per_frame));
    out.push_back(std::move(r));
  }
  return out;
}

const quantity* model_output_bounds::of(channel_kind kind) const noexcept {
  return const_cast<model_output_bounds*>(this)->of(kind);
}

quantity* model_output_bounds::of(channel_kind kind) noexcept {
  switch (kind) {
    case channel_kind::marker: return nullptr;
    case channel_kind::angle: return &angle;
    case channel_kind::force: return &force;
    case channel_kind::moment: return &moment;
    case channel_kind::power: return &power;
    case channel_kind::scalar: return &scalar;
  }
  return nullptr;
}

source_identity source_identity::of(const trajectory& t) {
  source_identity id;
  id.labels = t.labels;
  id.rate_hz = t.rate_hz;
  id.kinds = t.kinds;
  id.units = t.units;
  id.parameters = t.parameters;
  const auto& a = t.analog;
  if (a.channel_count() > 0) {
    id.analog.rate_hz = a.rate_hz;
    id.analog.samples_per_frame = a.samples_per_frame;
    id.analog.general_scale = a.general_scale;
    id.analog.channels.resize(a.channel_count());
    for (std::size_t c = 0; c < a.channel_count(); ++c) {
      auto& ch = id.analog.channels[c];
      ch.label = clip(a.labels[c], 255);
      ch.description = c < a.descriptions.size() ? clip(a.descriptions[c], 255) : std::string();
      ch.unit = c < a.units.size() ? clip(a.units[c], 255) : std::string();
      ch.scale = a.scale[c];
      ch.offset = a.offset[c];
    }
  }
  return id;
}

struct session_pipeline::impl {
  pipeline_config cfg;
  source_identity id;
  codec::stream_encoder encoder;
  session_counters counters;
  std::uint64_t seq;
  std::uint32_t epoch = 1;

  bool started = false;
  bool finished = false;
  std::uint64_t first_frame = 0;       // session frame number of codec frame index 0
  std::uint64_t next_frame = 0;        // session frame number expected next
  std::int64_t rebase = 0;             // session frame = device counter + rebase
  std::uint64_t announced_end = 0;     // DROPs already cover session frames below this
  std::uint64_t knots_end = 0;         // previous KNOTS.frame_end
  std::uint64_t last_sync_frame = 0;
  std::uint64_t last_time_frame = 0;
  std::uint64_t sync_every = 1;        // frames
  std::uint64_t seek_every = 1;        // frames
  std::optional<std::uint64_t> last_seek_frame;
  std::uint64_t time_every = 1;        // frames
  std::uint64_t max_jump = 1;          // frames; a longer forward jump is a device restart

  std::vector<vec3> positions;
  std::vector<std::uint8_t> valid;
  std::vector<codec::batch> batches;
  std::vector<protocol::channel_info> channels;  // the DESCRIPTOR's table (empty: markers only)
  std::vector<double> codec_scale;               // per channel 2^scale_exponent (empty: all 1)
  std::uint64_t analog_end = 0;                  // ANALOG records cover frames below this

  impl(const pipeline_config& c, const source_identity& i, codec::stream_encoder e,
       std::vector<protocol::channel_info> table)
      : cfg(c), id(i), encoder(std::move(e)), seq(c.first_seq), channels(std::move(table)) {
    if (!channels.empty()) {
      codec_scale.resize(channels.size());
      for (std::size_t ch = 0; ch < channels.size(); ++ch) codec_scale[ch] = std::ldexp(1.0, channels[ch].scale_exponent);
    }
    const auto frames_of = [&](std::chrono::milliseconds d) {
      return std::max<std::uint64_t>(1, static_cast<std::uint64_t>(std::llround(double(d.count()) * id.rate_hz / 1000.0)));
    };
    sync_every = frames_of(cfg.sync_interval);
    seek_every = frames_of(cfg.seek_interval);
    time_every = frames_of(cfg.time_interval);
    max_jump = std::max<std::uint64_t>(1, static_cast<std::uint64_t>(id.rate_hz * 600.0));
  }

  void emit(protocol::message m, record_kind kind, std::vector<logged_record>& out, bool seek_point = false) {
    logged_record r;
    r.seq = seq;
    r.kind = kind;
    // Each form some consumer reads (cfg.forms), made once for all of them. Every field is
    // bounded where it is made (labels clipped, ranges ordered): a failure to encode is a bug,
    // not bad input.
    if (cfg.forms.version1) {
      auto bytes = protocol::encode_record(m);
      assert(bytes.ok());
      if (!bytes.ok()) return;
      counters.record_bytes += bytes->size();
      r.bytes = std::make_shared<const std::vector<std::uint8_t>>(std::move(*bytes));
    }
    if (cfg.forms.version2) {
      // Version 2, once for every version 2 client (and a SYNC also bare).
      std::vector<std::uint8_t> compact;
      if (protocol::encode_compact_record(m, compact)) r.compact = std::make_shared<const std::vector<std::uint8_t>>(std::move(compact));
      if (kind == record_kind::sync) {
        std::vector<std::uint8_t> bare;
        if (protocol::encode_compact_record(m, bare, 0, true))
          r.compact_bare = std::make_shared<const std::vector<std::uint8_t>>(std::move(bare));
      }
    }
    if (kind == record_kind::sync) r.seek_point = seek_point;
    if (cfg.forms.message) r.message = std::make_shared<const protocol::message>(std::move(m));
    counters.records += 1;
    out.push_back(std::move(r));
    ++seq;
  }

  void emit_descriptor(std::vector<logged_record>& out) {
    protocol::descriptor d;
    d.seq = seq;
    d.session = cfg.session;
    d.epoch = epoch;
    d.rate_hz = id.rate_hz;
    d.first_frame = first_frame;
    d.error_bound_mm = cfg.error_bound_mm;
    d.device_model = clip(id.device_model, 255);
    d.device_serial = clip(id.device_serial, 255);
    d.labels = id.labels;
    d.codec_descriptor = codec::serialize(encoder.descriptor());
    if (!channels.empty()) {
      d.position_units = protocol::units::per_channel;
      d.channels = channels;
    }
    emit(std::move(d), record_kind::descriptor, out);
  }

  // What the source says of the trial beyond its channels, right after the session's start.
  void emit_source_records(std::vector<logged_record>& out) {
    if (!id.parameters.empty()) {
      protocol::parameters p;
      p.seq = seq;
      p.format = id.parameters.format;
      p.processor = id.parameters.processor;
      p.section = id.parameters.bytes;
      emit(std::move(p), record_kind::data, out);
    }
    if (!id.analog.channels.empty()) {
      protocol::analog_setup a = id.analog;
      a.seq = seq;
      emit(std::move(a), record_kind::data, out);
    }
  }

  void emit_sync(std::vector<logged_record>& out) {
    protocol::sync s;
    s.seq = seq;
    s.epoch = epoch;
    s.frame = knots_end;
    s.state = encoder.sync_state();
    counters.syncs += 1;
    last_sync_frame = next_frame;
    // A seek point once a seek interval has passed since the last (the session's first SYNC,
    // at its DESCRIPTOR, is where a fresh decoder starts: no state needed).
    const bool seek = !last_seek_frame || next_frame >= *last_seek_frame + seek_every;
    if (seek) last_seek_frame = next_frame;
    emit(std::move(s), record_kind::sync, out, seek && counters.syncs > 1);
  }

  void emit_batches(bool final_flush, std::vector<logged_record>& out) {
    counters.max_error_mm = encoder.stats().max_error_mm;
    const std::uint64_t latency = encoder.descriptor().max_latency_frames;
    for (auto& b : batches) {
      protocol::knots k;
      k.seq = seq;
      k.epoch = epoch;
      // A batch emitted at frame L makes every frame up to L - latency final (the encoder's
      // latency bound); the last one, at finish, everything it was given.
      const std::int64_t through = final_flush ? b.last_frame + 1
                                               : b.last_frame + 1 - static_cast<std::int64_t>(latency);
      const std::uint64_t end = first_frame + static_cast<std::uint64_t>(std::max<std::int64_t>(0, through));
      k.frame_begin = knots_end;
      k.frame_end = std::max(knots_end, end);
      knots_end = k.frame_end;
      counters.raw_bytes = raw_xyz_bytes(knots_end - first_frame, id.labels.size());
      counters.knot_records += 1;
      counters.knots += b.knots;
      counters.payload_bytes += b.payload.size();
      k.payload = std::move(b.payload);
      emit(std::move(k), record_kind::data, out);
      for (const auto& g : b.gaps) {
        protocol::gap r;
        r.seq = seq;
        r.epoch = epoch;
        r.channel = static_cast<std::uint16_t>(g.channel);
        r.frame_begin = first_frame + static_cast<std::uint64_t>(g.first);
        r.frame_end = first_frame + static_cast<std::uint64_t>(g.last) + 1;
        counters.gaps += 1;
        emit(r, record_kind::data, out);
      }
    }
    batches.clear();
  }

  void emit_drop(std::uint64_t begin, std::uint64_t end, protocol::drop_reason reason,
                 std::vector<logged_record>& out) {
    begin = std::max(begin, announced_end);
    if (begin >= end) return;
    protocol::drop d;
    d.seq = seq;
    d.frame_begin = begin;
    d.frame_end = end;
    d.reason = reason;
    counters.frames_dropped += end - begin;
    announced_end = end;
    emit(d, record_kind::data, out);
  }

  void emit_time(const frame& f, std::uint64_t session_frame, std::int64_t utc_ns,
                 std::vector<logged_record>& out) {
    protocol::time_sync t;
    t.seq = seq;
    t.device_frame = session_frame;
    t.device_time_us = f.device_time_us;
    t.host_monotonic_ns = f.host_time_ns;
    t.utc_ns = utc_ns;
    // The host time is the frame's arrival: transport latency (USB/serial, about a frame) bounds
    // the error of the correlation.
    t.uncertainty_ns = static_cast<std::uint64_t>(1e9 / id.rate_hz);
    last_time_frame = session_frame;
    emit(t, record_kind::data, out);
  }
};

session_pipeline::session_pipeline(std::unique_ptr<impl> p) : impl_(std::move(p)) {}
session_pipeline::session_pipeline(session_pipeline&&) noexcept = default;
session_pipeline& session_pipeline::operator=(session_pipeline&&) noexcept = default;
session_pipeline::~session_pipeline() = default;

result<session_pipeline> session_pipeline::create(const pipeline_config& config, const source_identity& id) {
  // A source of analog channels alone (an EMG file) is a session of zero channels: its KNOTS
  // are empty and only make its frames final (docs/protocol.md §4.12).
  if (id.labels.empty() && id.analog.channels.empty()) return make_error("the source has no markers and no analog channels");
  if (id.labels.size() > 65535) return make_error("the source has more than 65535 markers");
  if (!(id.rate_hz > 0) || !std::isfinite(id.rate_hz)) return make_error("the source has no frame rate");
  codec::encoder_config ec;
  ec.error_bound_mm = config.error_bound_mm;
  ec.rate_hz = id.rate_hz;
  ec.channel_count = static_cast<std::uint32_t>(id.labels.size());
  ec.max_latency = config.max_latency;
  ec.codec_version = config.codec_version;
  if (config.batch_interval.count() > 0) {
    const double frames = std::round(double(config.batch_interval.count()) * id.rate_hz / 1e6);
    ec.batch_frames = static_cast<std::uint32_t>(std::clamp(frames, 1.0, 65535.0));
  } else if (config.batch_max_samples > 0) {
    // The encoder clamps to its latency in frames: this only ever shortens the batch.
    ec.batch_frames = static_cast<std::uint32_t>(std::max<std::size_t>(1, config.batch_max_samples / std::max<std::size_t>(1, id.labels.size())));
  }
  auto table = channel_table(config, id);
  if (!table) return table.err();
  if (!id.analog.channels.empty()) {
    if (id.analog.channels.size() > 65535) return make_error("the source has more than 65535 analog channels");
    if (!(id.analog.rate_hz > 0) || !std::isfinite(id.analog.rate_hz) || id.analog.samples_per_frame == 0 ||
        id.analog.samples_per_frame > 65535)
      return make_error("the source's analog channels have no rate");
  }
  auto enc = codec::stream_encoder::create(ec);
  if (!enc) return make_error("codec: " + enc.err().message);
  source_identity clipped = id;
  for (auto& l : clipped.labels) l = clip(l, 255);
  return session_pipeline(std::make_unique<impl>(config, clipped, std::move(*enc), std::move(*table)));
}

void session_pipeline::push(const frame& f, std::int64_t utc_ns, std::vector<logged_record>& out) {
  auto& s = *impl_;
  assert(!s.finished);
  if (s.finished) return;
  if (f.marker_count() != s.id.labels.size() || f.status.size() != f.marker_count()) {
    s.counters.invalid_frames += 1;
    return;
  }
  if (!s.started) {
    s.started = true;
    s.first_frame = f.counter;
    s.rebase = 0;
    s.next_frame = f.counter;
    s.knots_end = f.counter;
    s.announced_end = f.counter;
    s.emit_descriptor(out);
    s.emit_sync(out);
    s.emit_time(f, f.counter, utc_ns, out);
    s.emit_source_records(out);
    s.analog_end = f.counter;
  }
  std::uint64_t frame_no = static_cast<std::uint64_t>(static_cast<std::int64_t>(f.counter) + s.rebase);
  if (frame_no < s.next_frame || frame_no - s.next_frame > s.max_jump) {
    // The device restarted its counter (or leapt implausibly): the session goes on, numbered on.
    s.rebase = static_cast<std::int64_t>(s.next_frame) - static_cast<std::int64_t>(f.counter);
    frame_no = s.next_frame;
  }
  if (frame_no > s.next_frame) s.emit_drop(s.next_frame, frame_no, protocol::drop_reason::counter_jump, out);

  if (frame_no - s.last_sync_frame >= s.sync_every) s.emit_sync(out);
  if (frame_no - s.last_time_frame >= s.time_every) s.emit_time(f, frame_no, utc_ns, out);

  const std::size_t n = f.marker_count();
  s.valid.resize(n);
  for (std::size_t m = 0; m < n; ++m) s.valid[m] = f.valid(m) ? 1 : 0;
  std::span<const vec3> values = f.positions_mm;
  if (!s.codec_scale.empty()) {
    // Model outputs go through the codec in units of their own bound (exact: powers of two).
    s.positions.resize(n);
    for (std::size_t m = 0; m < n; ++m) {
      const double k = s.codec_scale[m];
      s.positions[m] = vec3{f.positions_mm[m].x * k, f.positions_mm[m].y * k, f.positions_mm[m].z * k};
    }
    values = s.positions;
  }
  auto r = s.encoder.push(static_cast<std::int64_t>(frame_no - s.first_frame), values, s.valid, s.batches);
  assert(r.ok());
  (void)r;
  s.counters.frames_in += 1;
  s.next_frame = frame_no + 1;
  s.emit_batches(false, out);
}

void session_pipeline::dropped(std::uint64_t begin, std::uint64_t end, protocol::drop_reason reason,
                               std::vector<logged_record>& out) {
  auto& s = *impl_;
  if (!s.started || s.finished || begin >= end) return;
  const auto b = static_cast<std::uint64_t>(static_cast<std::int64_t>(begin) + s.rebase);
  const auto e = static_cast<std::uint64_t>(static_cast<std::int64_t>(end) + s.rebase);
  s.emit_drop(std::max(b, s.next_frame), e, reason, out);
}

void session_pipeline::device_event(protocol::device_event_kind kind, const std::string& text,
                                    std::vector<logged_record>& out) {
  auto& s = *impl_;
  if (!s.started || s.finished) return;  // before the DESCRIPTOR there is no session to tell
  protocol::device_event e;
  e.seq = s.seq;
  e.kind = kind;
  e.frame = s.next_frame == 0 ? 0 : s.next_frame - 1;
  e.text = clip(text, protocol::k_max_text_length);
  s.emit(e, record_kind::data, out);
}

void session_pipeline::push_analog(std::uint64_t frame_begin, std::uint64_t frame_end, std::vector<float> stored,
                                   std::vector<logged_record>& out) {
  auto& s = *impl_;
  const auto& a = s.id.analog;
  const std::uint64_t values_per_frame = std::uint64_t(a.samples_per_frame) * a.channels.size();
  assert(s.started && !s.finished && frame_begin < frame_end && frame_begin >= s.analog_end &&
         stored.size() == (frame_end - frame_begin) * values_per_frame);
  if (!s.started || s.finished || a.channels.empty() || frame_begin >= frame_end || frame_begin < s.analog_end ||
      stored.size() != (frame_end - frame_begin) * values_per_frame)
    return;
  protocol::analog r;
  r.seq = s.seq;
  r.frame_begin = frame_begin;
  r.frame_end = frame_end;
  r.channel_count = static_cast<std::uint16_t>(a.channels.size());
  r.stored = std::move(stored);
  s.analog_end = frame_end;
  s.emit(std::move(r), record_kind::data, out);
}

const std::vector<protocol::channel_info>& session_pipeline::channels() const noexcept { return impl_->channels; }


void session_pipeline::finish(protocol::end_reason reason, std::vector<logged_record>& out) {
  auto& s = *impl_;
  if (s.finished) return;
  s.finished = true;
  if (!s.started) return;  // no DESCRIPTOR was sent: there is no session to end
  s.encoder.finish(s.batches);
  s.emit_batches(true, out);
  protocol::end e;
  e.seq = s.seq;
  e.reason = reason;
  e.frames_in = s.counters.frames_in;
  e.frames_dropped = s.counters.frames_dropped;
  e.knot_records = s.counters.knot_records;
  e.payload_bytes = s.counters.payload_bytes;
  s.emit(e, record_kind::data, out);
}

const session_counters& session_pipeline::counters() const noexcept { return impl_->counters; }
std::uint64_t session_pipeline::next_seq() const noexcept { return impl_->seq; }
bool session_pipeline::finished() const noexcept { return impl_->finished; }
bool session_pipeline::started() const noexcept { return impl_->started; }
std::uint64_t session_pipeline::next_frame() const noexcept { return impl_->next_frame; }
const source_identity& session_pipeline::identity() const noexcept { return impl_->id; }
const pipeline_config& session_pipeline::config() const noexcept { return impl_->cfg; }

}  // namespace knotstream::session
