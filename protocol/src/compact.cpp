#include "knotstream/protocol/compact.hpp"

#include <algorithm>
#include <string>
#include <type_traits>

#include "body_writer.hpp"
#include "knotstream/protocol/crc32c.hpp"
#include "bytes_io.hpp"
#include "knotstream/protocol/body_parser.hpp"
#include "knotstream/protocol/encoder.hpp"
#include "analog_coding.hpp"
#include "validate.hpp"
#include "zstd_frame.hpp"

namespace knotstream::protocol {
namespace {

using detail::byte_reader;
using detail::byte_writer;

// ---- state ------------------------------------------------------------------------------------

result<std::uint64_t> implicit_seq(const compact_state& st, const char* what) {
  if (!st.next_seq) return make_error(std::string(what) + " with an implicit sequence number before any explicit one");
  return *st.next_seq;
}
result<std::uint32_t> implicit_epoch(const compact_state& st, const char* what) {
  if (!st.epoch) return make_error(std::string(what) + " before any DESCRIPTOR");
  return *st.epoch;
}

// ---- labels: front coding ----------------------------------------------------------------------
// Each label is the number of leading bytes it shares with the previous label, then the rest
// (§9.4): marker sets name their markers with common prefixes ("LASI", "LKNE", "Subject:LASI").

std::size_t varint_size(std::uint64_t v) {
  std::size_t n = 1;
  for (; v >= 0x80; v >>= 7) ++n;
  return n;
}

std::size_t shared_prefix(const std::string& a, const std::string& b) {
  const std::size_t n = std::min({a.size(), b.size(), std::size_t{255}});
  std::size_t i = 0;
  while (i < n && a[i] == b[i]) ++i;
  return i;
}

// The label list (§9.4): front-coded, then stored plain or as one zstd frame, whichever is
// smaller (a long marker set, "Subject:LASI" ... "Subject:RKneeMoment", shrinks 3-4x).
constexpr int k_label_zstd_level = 19;

void front_code(const std::vector<std::string>& labels, std::vector<std::uint8_t>& out) {
  byte_writer w(out);
  const std::string none;
  for (std::size_t i = 0; i < labels.size(); ++i) {
    const std::string& prev = i == 0 ? none : labels[i - 1];
    const std::size_t k = shared_prefix(prev, labels[i]);
    w.u8(static_cast<std::uint8_t>(k));
    w.vstr(std::string_view(labels[i]).substr(k));
  }
}

void write_labels(byte_writer& w, const std::vector<std::string>& labels) {
  std::vector<std::uint8_t> plain;
  front_code(labels, plain);
  const auto packed = detail::zstd_compress(plain, k_label_zstd_level);
  const bool use_zstd = packed.size() + varint_size(plain.size()) < plain.size();
  w.varint(labels.size());
  w.u8(use_zstd ? 1 : 0);
  if (use_zstd) {
    w.varint(plain.size());
    w.vblob(packed);
  } else {
    w.raw(plain);
  }
}

// ---- channel table (§9.3) ------------------------------------------------------------------------

void write_channel_table(byte_writer& w, const std::vector<channel_info>& channels) {
  std::size_t runs = 0;
  detail::for_each_channel_run(channels, [&runs](std::size_t, const channel_info&) { ++runs; });
  w.varint(runs);
  detail::for_each_channel_run(channels, [&w](std::size_t count, const channel_info& c) {
    w.varint(count);
    w.u8(static_cast<std::uint8_t>(c.kind));
    w.vstr(c.unit);
    w.f64(c.error_bound);
    w.zigzag(c.scale_exponent);
  });
}

// ---- encoding ----------------------------------------------------------------------------------

// Carried GAPs, packed (§9.4): each GAP's channel and end as deltas from the previous GAP's (the
// first's from channel 0 and the KNOTS frame_end), its frame count, all in one zstd frame. Many
// short occlusions (a marker seen every other frame) repeat the same few bytes, which zstd folds
// to almost nothing: 150 bytes of 50 one-frame GAPs pack into 28. Written only from this many
// GAPs on, and only when smaller than the plain list.
constexpr std::size_t k_pack_gaps_from = 8;
constexpr int k_gap_zstd_level = 3;

void delta_code_gaps(std::span<const gap> gaps, std::uint64_t frame_end, std::vector<std::uint8_t>& out) {
  byte_writer w(out);
  std::uint16_t channel = 0;
  std::uint64_t end = frame_end;
  for (const auto& g : gaps) {
    w.zigzag(static_cast<std::int64_t>(g.channel) - static_cast<std::int64_t>(channel));
    w.zigzag(static_cast<std::int64_t>(g.frame_end - end));
    w.varint(g.frame_end - g.frame_begin);
    channel = g.channel;
    end = g.frame_end;
  }
}

// `out`: count, delta-coded size, vblob of the zstd frame; left empty when not smaller than
// `plain_size` bytes (the plain list and its count).
void pack_gaps(std::span<const gap> gaps, std::uint64_t frame_end, std::size_t plain_size,
               std::vector<std::uint8_t>& out) {
  std::vector<std::uint8_t> delta;
  delta_code_gaps(gaps, frame_end, delta);
  const auto z = detail::zstd_compress(delta, k_gap_zstd_level);
  byte_writer w(out);
  w.varint(gaps.size());
  w.varint(delta.size());
  w.vblob(z);
  if (out.size() + 1 >= plain_size + varint_size(gaps.size())) out.clear();
}

// KNOTS (§9.4): h = frame_count << 2 | carries_gaps << 1 | explicit_begin, [frame_begin],
// [gap count, then per GAP: channel, frame_end - KNOTS frame_end (ZigZag), frame count], payload.
result<void> write_knots(byte_writer& w, const knots& v, std::span<const gap> gaps, const compact_state& st,
                         const compact_options& o) {
  if (!st.next_seq || *st.next_seq != v.seq) return make_error("KNOTS sequence number is not the next one");
  if (!st.epoch || *st.epoch != v.epoch) return make_error("KNOTS epoch is not the current one");
  if (gaps.size() > k_max_carried_gaps) return make_error("too many GAPs for one KNOTS");
  const std::uint64_t count = v.frame_end - v.frame_begin;
  if (count > (UINT64_MAX >> 2)) return make_error("KNOTS frame range too long");
  for (std::size_t i = 0; i < gaps.size(); ++i) {
    const auto& g = gaps[i];
    if (g.seq != v.seq + 1 + i || g.epoch != v.epoch) return make_error("a carried GAP must follow its KNOTS");
    if (g.frame_begin >= g.frame_end) return make_error("GAP range is empty");
  }
  const bool implicit = o.implicit_frame_begin && st.position && *st.position == v.frame_begin;
  w.varint((count << 2) | (gaps.empty() ? 0u : 2u) | (implicit ? 0u : 1u));
  if (!implicit) w.varint(v.frame_begin);
  if (!gaps.empty()) {
    std::vector<std::uint8_t> packed, plain;
    byte_writer pw(plain);
    for (const auto& g : gaps) {
      pw.varint(g.channel);
      pw.zigzag(static_cast<std::int64_t>(g.frame_end - v.frame_end));
      pw.varint(g.frame_end - g.frame_begin);
    }
    if (gaps.size() >= k_pack_gaps_from) pack_gaps(gaps, v.frame_end, plain.size(), packed);
    if (!packed.empty()) {
      w.varint(0);
      w.raw(packed);
    } else {
      w.varint(gaps.size());
      w.raw(plain);
    }
  }
  w.raw(v.payload);
  return {};
}

result<void> write_compact(byte_writer& w, const message& m, const compact_state& st, const compact_options& o) {
  return std::visit(
      [&](const auto& v) -> result<void> {
        using T = std::decay_t<decltype(v)>;
        const auto same_seq = [&](std::uint64_t seq, const char* what) -> result<void> {
          auto s = implicit_seq(st, what);
          if (!s) return s.err();
          if (*s != seq) return make_error(std::string(what) + " sequence number is not the next one");
          return {};
        };
        const auto same_epoch = [&](std::uint32_t epoch, const char* what) -> result<void> {
          auto e = implicit_epoch(st, what);
          if (!e) return e.err();
          if (*e != epoch) return make_error(std::string(what) + " epoch is not the current one");
          return {};
        };
        if constexpr (std::is_same_v<T, descriptor>) {
          w.varint(v.seq);
          w.raw(v.session);
          w.varint(v.epoch);
          w.f64(v.rate_hz);
          w.varint(v.first_frame);
          w.f64(v.error_bound_mm);
          w.u8(static_cast<std::uint8_t>(v.position_units));
          w.vstr(v.device_model);
          w.vstr(v.device_serial);
          write_labels(w, v.labels);
          if (v.position_units == units::per_channel) write_channel_table(w, v.channels);
          w.raw(v.codec_descriptor);
        } else if constexpr (std::is_same_v<T, knots>) {
          return write_knots(w, v, {}, st, o);
        } else if constexpr (std::is_same_v<T, sync>) {
          if (o.elide_sync_state) {
            if (auto ok = same_seq(v.seq, "SYNC"); !ok) return ok;
            if (auto ok = same_epoch(v.epoch, "SYNC"); !ok) return ok;
            if (!st.position || *st.position != v.frame) return make_error("a bare SYNC must be at the next batch's frame");
            return {};  // empty body: a bare sync point
          }
          if (v.state.empty()) return make_error("a SYNC with a state must have a non-empty state");
          w.varint(v.seq);
          w.varint(v.epoch);
          w.varint(v.frame);
          w.raw(v.state);
        } else if constexpr (std::is_same_v<T, gap>) {
          if (auto ok = same_seq(v.seq, "GAP"); !ok) return ok;
          if (auto ok = same_epoch(v.epoch, "GAP"); !ok) return ok;
          w.varint(v.channel);
          w.varint(v.frame_begin);
          w.varint(v.frame_end - v.frame_begin);
        } else if constexpr (std::is_same_v<T, drop>) {
          if (auto ok = same_seq(v.seq, "DROP"); !ok) return ok;
          w.varint(v.frame_begin);
          w.varint(v.frame_end - v.frame_begin);
          w.u8(static_cast<std::uint8_t>(v.reason));
        } else if constexpr (std::is_same_v<T, skip>) {
          w.varint(v.seq_begin);
          w.varint(v.seq_end - v.seq_begin);
          w.u8(static_cast<std::uint8_t>(v.reason));
        } else if constexpr (std::is_same_v<T, time_sync>) {
          if (auto ok = same_seq(v.seq, "TIME"); !ok) return ok;
          w.varint(v.device_frame);
          w.varint(v.device_time_us);
          w.zigzag(v.host_monotonic_ns);
          w.zigzag(v.utc_ns);
          w.varint(v.uncertainty_ns);
        } else if constexpr (std::is_same_v<T, device_event>) {
          if (auto ok = same_seq(v.seq, "DEVICE_EVENT"); !ok) return ok;
          w.u8(static_cast<std::uint8_t>(v.kind));
          w.varint(v.frame);
          w.raw(v.text);
        } else if constexpr (std::is_same_v<T, parameters>) {
          if (auto ok = same_seq(v.seq, "PARAMETERS"); !ok) return ok;
          w.u8(v.format);
          w.u8(v.processor);
          w.varint(v.section.size());
          w.raw(detail::zstd_compress(v.section, detail::k_parameters_zstd_level));
        } else if constexpr (std::is_same_v<T, analog_setup>) {
          if (auto ok = same_seq(v.seq, "ANALOG_SETUP"); !ok) return ok;
          w.f64(v.rate_hz);
          w.varint(v.samples_per_frame);
          w.f64(v.general_scale);
          w.varint(v.channels.size());
          for (const auto& c : v.channels) {
            w.vstr(c.label);
            w.vstr(c.description);
            w.vstr(c.unit);
            w.f64(c.scale);
            w.f64(c.offset);
          }
        } else if constexpr (std::is_same_v<T, analog>) {
          if (auto ok = same_seq(v.seq, "ANALOG"); !ok) return ok;
          const auto coded = detail::code_analog(v.stored, v.channel_count);
          w.varint(v.frame_begin);
          w.varint(v.frame_end - v.frame_begin);
          w.varint(v.channel_count);
          w.u8(static_cast<std::uint8_t>(coded.coding));
          w.varint(v.stored.size());
          w.raw(coded.frame);
        } else if constexpr (std::is_same_v<T, end>) {
          w.varint(v.seq);
          w.u8(static_cast<std::uint8_t>(v.reason));
          w.varint(v.frames_in);
          w.varint(v.frames_dropped);
          w.varint(v.knot_records);
          w.varint(v.payload_bytes);
        } else if constexpr (std::is_same_v<T, index>) {
          w.varint(v.entries.size());
          for (const auto& e : v.entries) {
            w.varint(e.seq);
            w.varint(e.frame);
            w.varint(e.offset);
          }
        } else {
          // Connection records, STATS and unknown records keep their version 1 bodies.
          detail::write_body_v1(w, m);
        }
        return {};
      },
      m);
}

// ---- parsing -----------------------------------------------------------------------------------

struct reader_state {
  byte_reader r;
  const compact_state& st;
  std::vector<gap>* gaps = nullptr;
  std::string problem;
  std::size_t problem_at = 0;

  void fail(std::string what) {
    if (problem.empty()) {
      problem = std::move(what);
      problem_at = r.pos();
    }
  }
  std::uint64_t seq(const char* what) {
    auto s = implicit_seq(st, what);
    if (!s) fail(s.err().message);
    return s ? *s : 0;
  }
  std::uint32_t epoch(const char* what) {
    auto e = implicit_epoch(st, what);
    if (!e) fail(e.err().message);
    return e ? *e : 0;
  }
  std::uint32_t u32_varint(const char* what) {
    const std::uint64_t v = r.varint();
    if (v > 0xFFFFFFFFu) fail(std::string(what) + " does not fit 32 bits");
    return static_cast<std::uint32_t>(v);
  }
  // [begin, begin + count) without overflow; count ≥ 1 where `nonempty`.
  void range(std::uint64_t& begin, std::uint64_t& end, bool nonempty, const char* what) {
    begin = r.varint();
    const std::uint64_t count = r.varint();
    if (nonempty && count == 0 && !r.failed()) fail(std::string(what) + " range is empty");
    if (count > UINT64_MAX - begin) fail(std::string(what) + " range overflows");
    end = begin + count;
  }
};

void parse_front_coded(reader_state& p, byte_reader& r, std::uint64_t n, std::vector<std::string>& labels) {
  if (n * 2 > r.remaining()) return p.fail("channel count exceeds the labels");
  labels.reserve(static_cast<std::size_t>(n));
  for (std::uint64_t i = 0; i < n && !r.failed() && p.problem.empty(); ++i) {
    const std::uint8_t k = r.u8();
    std::string rest;
    r.vstr(rest, 255);
    const std::string prev = labels.empty() ? std::string() : labels.back();
    if (k > prev.size()) return p.fail("label shares more bytes than the previous label has");
    if (std::size_t(k) + rest.size() > 255) return p.fail("label longer than 255 bytes");
    labels.push_back(prev.substr(0, k) + rest);
  }
  if (r.failed()) p.fail("labels end early");
}

void parse_labels(reader_state& p, std::vector<std::string>& labels) {
  const std::uint64_t n = p.r.varint();
  if (n > 65535) return p.fail("more than 65535 channels");
  const std::uint8_t coding = p.r.u8();
  if (p.r.failed()) return;
  if (coding == 0) {
    // Plain: the front-coded labels in place, up to the codec descriptor.
    const std::size_t start = p.r.pos();
    byte_reader inner = p.r;
    parse_front_coded(p, inner, n, labels);
    std::span<const std::uint8_t> used;
    (void)p.r.take(inner.pos() - start, used);
    return;
  }
  if (coding != 1) return p.fail("unknown label coding");
  const std::uint64_t plain_size = p.r.varint();
  std::vector<std::uint8_t> packed;
  p.r.vblob(packed);
  if (p.r.failed()) return;
  // Every label takes 2 to 257 bytes front-coded: a larger claim is refused before allocating.
  if (plain_size < n * 2 || plain_size > n * 257) return p.fail("label block size does not fit the channel count");
  auto plain = detail::zstd_decompress_exact(packed, plain_size, "label block");
  if (!plain) return p.fail(plain.err().message);
  byte_reader inner(*plain);
  parse_front_coded(p, inner, n, labels);
  if (p.problem.empty() && !inner.at_end()) p.fail("bytes left over in the label block");
}

// Runs of equal channels (§9.3), bounded by the channel count and the body before reserving.
void parse_channel_table(reader_state& p, std::size_t channel_count, std::vector<channel_info>& out) {
  const std::uint64_t runs = p.r.varint();
  if (p.r.failed()) return;
  if (runs == 0) return p.fail("channel table has no runs");
  // A run covers at least one channel and takes at least 12 bytes.
  if (runs > channel_count || runs * 12 > p.r.remaining())
    return p.fail("channel table run count exceeds the channels or the body");
  out.reserve(channel_count);
  for (std::uint64_t i = 0; i < runs && !p.r.failed(); ++i) {
    const std::uint64_t count = p.r.varint();
    channel_info c;
    c.kind = static_cast<channel_kind>(p.r.u8());
    p.r.vstr(c.unit, 255);
    c.error_bound = p.r.f64();
    const std::int64_t e = p.r.zigzag();
    if (p.r.failed()) return;
    if (e < -64 || e > 64) return p.fail("channel scale exponent outside [-64, 64]");
    c.scale_exponent = static_cast<std::int8_t>(e);
    if (count == 0) return p.fail("channel table run of 0 channels");
    if (count > channel_count - out.size()) return p.fail("channel table runs exceed the channel count");
    out.insert(out.end(), static_cast<std::size_t>(count), c);
  }
  if (!p.r.failed() && out.size() != channel_count) p.fail("channel table runs do not cover every channel");
}

template <class T>
void parse_fields(reader_state& p, T& v);

template <> void parse_fields(reader_state& p, descriptor& v) {
  v.seq = p.r.varint();
  p.r.array(v.session);
  v.epoch = p.u32_varint("DESCRIPTOR epoch");
  v.rate_hz = p.r.f64();
  v.first_frame = p.r.varint();
  v.error_bound_mm = p.r.f64();
  v.position_units = static_cast<units>(p.r.u8());
  p.r.vstr(v.device_model, 255);
  p.r.vstr(v.device_serial, 255);
  parse_labels(p, v.labels);
  if (v.position_units == units::per_channel && p.problem.empty()) parse_channel_table(p, v.labels.size(), v.channels);
  p.r.rest(v.codec_descriptor);
}
template <> void parse_fields(reader_state& p, parameters& v) {
  v.seq = p.seq("PARAMETERS");
  v.format = p.r.u8();
  v.processor = p.r.u8();
  const std::uint64_t plain_size = p.r.varint();
  if (p.r.failed()) return;
  if (plain_size == 0 || plain_size > k_max_parameters_size) return p.fail("PARAMETERS size outside [1, 16 MiB]");
  std::span<const std::uint8_t> frame;
  if (!p.r.take(p.r.remaining(), frame)) return;
  auto section = detail::zstd_decompress_exact(frame, plain_size, "PARAMETERS section");
  if (!section) return p.fail(section.err().message);
  v.section = std::move(*section);
}
template <> void parse_fields(reader_state& p, analog_setup& v) {
  v.seq = p.seq("ANALOG_SETUP");
  v.rate_hz = p.r.f64();
  const std::uint64_t spf = p.r.varint();
  if (spf > 65535) return p.fail("analog samples per frame outside [1, 65535]");
  v.samples_per_frame = static_cast<std::uint32_t>(spf);
  v.general_scale = p.r.f64();
  const std::uint64_t n = p.r.varint();
  // Each channel takes at least 19 bytes (three empty strings, two doubles).
  if (n > 65535 || n * 19 > p.r.remaining()) return p.fail("analog channel count exceeds the body");
  v.channels.reserve(static_cast<std::size_t>(n));
  for (std::uint64_t i = 0; i < n && !p.r.failed(); ++i) {
    auto& c = v.channels.emplace_back();
    p.r.vstr(c.label, 255);
    p.r.vstr(c.description, 255);
    p.r.vstr(c.unit, 255);
    c.scale = p.r.f64();
    c.offset = p.r.f64();
  }
}
template <> void parse_fields(reader_state& p, analog& v) {
  v.seq = p.seq("ANALOG");
  p.range(v.frame_begin, v.frame_end, true, "ANALOG");
  const std::uint64_t channels = p.r.varint();
  const std::uint8_t coding = p.r.u8();
  const std::uint64_t value_count = p.r.varint();
  std::span<const std::uint8_t> frame;
  if (!p.r.take(p.r.remaining(), frame) || !p.problem.empty()) return;
  if (channels > 65535) return p.fail("analog channel count outside [1, 65535]");
  v.channel_count = static_cast<std::uint16_t>(channels);
  auto got = detail::decode_analog(coding, frame, value_count, v.channel_count);
  if (!got) return p.fail(got.err().message);
  v.stored = std::move(*got);
}
template <> void parse_fields(reader_state& p, knots& v) {
  v.seq = p.seq("KNOTS");
  v.epoch = p.epoch("KNOTS");
  const std::uint64_t h = p.r.varint();
  const std::uint64_t count = h >> 2;
  if ((h & 1) != 0) {
    v.frame_begin = p.r.varint();
  } else if (p.st.position) {
    v.frame_begin = *p.st.position;
  } else {
    p.fail("KNOTS with an implicit first frame where the position is not known");
  }
  if (count > UINT64_MAX - v.frame_begin) p.fail("KNOTS frame range overflows");
  v.frame_end = v.frame_begin + count;
  if ((h & 2) != 0) {
    if (p.gaps == nullptr) return p.fail("KNOTS carries GAPs where none may be");
    std::uint64_t n = p.r.varint();
    const bool packed = n == 0 && !p.r.failed();
    std::vector<std::uint8_t> delta;
    byte_reader list = p.r;  // the plain list is read in place
    if (packed) {
      n = p.r.varint();
      const std::uint64_t delta_size = p.r.varint();
      std::vector<std::uint8_t> z;
      p.r.vblob(z);
      if (p.r.failed()) return;
      // A GAP takes 3 to 30 bytes delta-coded: a larger claim is refused before allocating.
      if (n == 0 || n > k_max_carried_gaps || delta_size < n * 3 || delta_size > n * 30)
        return p.fail("packed GAP list size out of range");
      auto plain = detail::zstd_decompress_exact(z, delta_size, "packed GAP list");
      if (!plain) return p.fail(plain.err().message);
      delta = std::move(*plain);
      list = byte_reader(delta);
    } else if (n == 0 || n > k_max_carried_gaps || n * 3 > p.r.remaining()) {
      return p.fail("carried GAP count out of range");
    }
    p.gaps->reserve(static_cast<std::size_t>(n));
    std::int64_t channel = 0;
    std::uint64_t end = v.frame_end;
    for (std::uint64_t i = 0; i < n && !list.failed() && p.problem.empty(); ++i) {
      gap g;
      g.seq = v.seq + 1 + i;
      g.epoch = v.epoch;
      const std::int64_t c = packed ? channel + list.zigzag() : static_cast<std::int64_t>(list.varint());
      if (c < 0 || c > 65535) return p.fail("GAP channel does not fit 16 bits");
      g.channel = static_cast<std::uint16_t>(c);
      const std::uint64_t base = packed ? end : v.frame_end;
      const std::int64_t end_rel = list.zigzag();
      const std::uint64_t len = list.varint();
      const std::uint64_t e = base + static_cast<std::uint64_t>(end_rel);
      if ((end_rel < 0 && e > base) || (end_rel > 0 && e < base)) return p.fail("GAP end overflows");
      if (len == 0 || len > e) return p.fail("GAP range is empty or starts before frame 0");
      g.frame_begin = e - len;
      g.frame_end = e;
      p.gaps->push_back(g);
      channel = c;
      end = e;
    }
    if (packed) {
      if (list.failed() || !list.at_end()) return p.fail("packed GAP list does not hold its GAPs exactly");
    } else {
      p.r = list;
    }
  }
  p.r.rest(v.payload);
}
template <> void parse_fields(reader_state& p, sync& v) {
  if (p.r.at_end()) {  // a bare sync point (§9.3)
    v.seq = p.seq("SYNC");
    v.epoch = p.epoch("SYNC");
    if (!p.st.position) p.fail("a bare SYNC where the position is not known");
    v.frame = p.st.position.value_or(0);
    return;
  }
  v.seq = p.r.varint();
  v.epoch = p.u32_varint("SYNC epoch");
  v.frame = p.r.varint();
  p.r.rest(v.state);
  if (v.state.empty() && !p.r.failed()) p.fail("a SYNC with a frame has no state");
}
template <> void parse_fields(reader_state& p, gap& v) {
  v.seq = p.seq("GAP");
  v.epoch = p.epoch("GAP");
  const std::uint64_t c = p.r.varint();
  if (c > 65535) p.fail("GAP channel does not fit 16 bits");
  v.channel = static_cast<std::uint16_t>(c);
  p.range(v.frame_begin, v.frame_end, true, "GAP");
}
template <> void parse_fields(reader_state& p, drop& v) {
  v.seq = p.seq("DROP");
  p.range(v.frame_begin, v.frame_end, true, "DROP");
  v.reason = static_cast<drop_reason>(p.r.u8());
}
template <> void parse_fields(reader_state& p, skip& v) {
  p.range(v.seq_begin, v.seq_end, true, "SKIP");
  v.reason = static_cast<skip_reason>(p.r.u8());
}
template <> void parse_fields(reader_state& p, time_sync& v) {
  v.seq = p.seq("TIME");
  v.device_frame = p.r.varint();
  v.device_time_us = p.r.varint();
  v.host_monotonic_ns = p.r.zigzag();
  v.utc_ns = p.r.zigzag();
  v.uncertainty_ns = p.r.varint();
}
template <> void parse_fields(reader_state& p, device_event& v) {
  v.seq = p.seq("DEVICE_EVENT");
  v.kind = static_cast<device_event_kind>(p.r.u8());
  v.frame = p.r.varint();
  if (p.r.remaining() > k_max_text_length) p.fail("text longer than 1024 bytes");
  p.r.rest(v.text);
}
template <> void parse_fields(reader_state& p, end& v) {
  v.seq = p.r.varint();
  v.reason = static_cast<end_reason>(p.r.u8());
  v.frames_in = p.r.varint();
  v.frames_dropped = p.r.varint();
  v.knot_records = p.r.varint();
  v.payload_bytes = p.r.varint();
}
template <> void parse_fields(reader_state& p, index& v) {
  const std::uint64_t n = p.r.varint();
  if (n * 3 > p.r.remaining()) return p.fail("index count exceeds the body");
  v.entries.resize(static_cast<std::size_t>(n));
  for (auto& e : v.entries) {
    e.seq = p.r.varint();
    e.frame = p.r.varint();
    e.offset = p.r.varint();
  }
}

template <class T>
result<message> parse_as(std::span<const std::uint8_t> body, const compact_state& st, std::vector<gap>* gaps = nullptr) {
  reader_state p{byte_reader(body), st, gaps, {}, 0};
  T v{};
  parse_fields(p, v);
  if (!p.problem.empty()) return make_error(p.problem, p.problem_at);
  if (p.r.failed()) return make_error("record body too short or malformed for its fields", body.size());
  if (!p.r.at_end()) return make_error("bytes left over after the last field", p.r.pos());
  message m(std::move(v));
  if (auto ok = detail::validate_fields(m); !ok) return make_error(ok.err().message, 0);
  if (gaps != nullptr) {
    for (const auto& g : *gaps) {
      if (auto ok = detail::validate_fields(message(g)); !ok) return make_error("carried GAP: " + ok.err().message, 0);
    }
  }
  return m;
}

}  // namespace

void compact_state::account(const message& m) {
  if (const auto* s = std::get_if<skip>(&m)) {
    next_seq = s->seq_end;
    position.reset();  // the records skipped may have moved it
    return;
  }
  const auto seq = session_seq(m);
  if (!seq) return;
  if (const auto* d = std::get_if<descriptor>(&m)) {
    if (!session || *session != d->session) {
      session = d->session;
      position = d->first_frame;
    }
    // A new epoch of the same session continues its frames: the position stays.
    epoch = d->epoch;
  } else if (const auto* k = std::get_if<knots>(&m)) {
    position = k->frame_end;
  } else if (const auto* y = std::get_if<sync>(&m)) {
    position = y->frame;
  }
  next_seq = *seq + 1;
}

compact_state compact_state_of(const session_validator& v) {
  compact_state c;
  c.next_seq = v.next_seq();
  c.epoch = v.epoch();
  c.session = v.session();
  return c;
}

result<void> encode_compact_record(const message& m, std::vector<std::uint8_t>& out, std::uint16_t flags,
                                   bool bare_sync) {
  const auto type = static_cast<std::uint16_t>(type_of(m));
  if (type > k_max_compact_type) return make_error("record type " + std::to_string(type) + " does not fit version 2");
  // The state a reader in step has before this record: its own seq and epoch, and for a bare
  // SYNC its own frame as the position.
  compact_state st;
  if (const auto seq = session_seq(m)) st.next_seq = *seq;
  std::visit(
      [&st](const auto& v) {
        using T = std::decay_t<decltype(v)>;
        if constexpr (std::is_same_v<T, knots> || std::is_same_v<T, gap>) st.epoch = v.epoch;
        if constexpr (std::is_same_v<T, sync>) {
          st.epoch = v.epoch;
          st.position = v.frame;
        }
      },
      m);
  compact_options o;
  o.elide_sync_state = bare_sync && std::holds_alternative<sync>(m);
  std::vector<std::uint8_t> body;
  if (auto ok = encode_compact_body(m, st, o, body); !ok) return ok;
  const std::size_t start = out.size();
  byte_writer w(out);
  w.u8(static_cast<std::uint8_t>(type | ((flags & k_flag_resent) != 0 ? k_compact_resent_bit : 0)));
  w.varint(body.size());
  w.raw(body);
  w.u32(crc32c(std::span<const std::uint8_t>(out.data() + start, out.size() - start)));
  return {};
}

namespace {

// Validate, then write a body with `write`; on any error `out` is left as it was.
template <class Write>
result<void> encode_checked(const message& m, std::vector<std::uint8_t>& out, Write write) {
  if (auto v = detail::validate_fields(m); !v) return v;
  const std::size_t start = out.size();
  byte_writer w(out);
  if (auto ok = write(w); !ok) {
    out.resize(start);
    return ok;
  }
  if (out.size() - start > k_max_body_length) {
    out.resize(start);
    return make_error("record body longer than the 16 MiB limit");
  }
  return {};
}

}  // namespace

result<void> encode_compact_body(const message& m, const compact_state& state, const compact_options& options,
                                 std::vector<std::uint8_t>& out) {
  return encode_checked(m, out, [&](byte_writer& w) { return write_compact(w, m, state, options); });
}

result<void> encode_compact_knots(const knots& k, std::span<const gap> gaps, const compact_state& state,
                                  const compact_options& options, std::vector<std::uint8_t>& out) {
  return encode_checked(message(k), out, [&](byte_writer& w) { return write_knots(w, k, gaps, state, options); });
}

result<message> parse_compact_body(std::uint16_t type, std::span<const std::uint8_t> body, const compact_state& st,
                                   std::vector<gap>* gaps) {
  if (gaps != nullptr) gaps->clear();
  switch (static_cast<record_type>(type)) {
    case record_type::descriptor: return parse_as<descriptor>(body, st);
    case record_type::knots: return parse_as<knots>(body, st, gaps);
    case record_type::sync: return parse_as<sync>(body, st);
    case record_type::gap: return parse_as<gap>(body, st);
    case record_type::drop: return parse_as<drop>(body, st);
    case record_type::skip: return parse_as<skip>(body, st);
    case record_type::time: return parse_as<time_sync>(body, st);
    case record_type::device_event: return parse_as<device_event>(body, st);
    case record_type::parameters: return parse_as<parameters>(body, st);
    case record_type::analog_setup: return parse_as<analog_setup>(body, st);
    case record_type::analog: return parse_as<analog>(body, st);
    case record_type::end: return parse_as<end>(body, st);
    case record_type::index: return parse_as<index>(body, st);
    default: return parse_body(type, body);  // version 1 bodies (connection records, STATS, unknown)
  }
}

}  // namespace knotstream::protocol
