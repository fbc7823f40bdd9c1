#include "knotstream/drivers/replay_file.hpp"

#include <algorithm>
#include <optional>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

#include "knotstream/session/sample_decoder.hpp"
#include "knotstream/session/trial_records.hpp"
#include "knotstream/formats/c3d.hpp"
#include "knotstream/formats/load.hpp"
#include "knotstream/formats/trc.hpp"
#include "knotstream/protocol/crc32c.hpp"
#include "knotstream/protocol/recording.hpp"

namespace knotstream::drivers {

namespace {

// docs/protocol.md §7: the first 7 bytes of every recording file (the 8th is 0). Only the
// letters are compared, so that a damaged or newer header still reads as a knotstream
// recording and the header check names what is wrong with it.
constexpr std::string_view k_ksr_magic = "KNSTREC";
constexpr std::string_view k_trc_magic = "PathFileType";
// A replay holds the whole recording in memory: refuse a file whose frame numbers would need
// more samples than this (a corrupt or hostile frame range), before allocating.
constexpr std::uint64_t k_max_samples = std::uint64_t{1} << 26;

bool starts_with(std::span<const std::uint8_t> bytes, std::string_view text) {
  return bytes.size() >= text.size() && std::equal(text.begin(), text.end(), bytes.begin(), [](char c, std::uint8_t b) {
           return static_cast<std::uint8_t>(c) == b;
         });
}

std::string lower_extension(const std::filesystem::path& path) {
  std::string ext = path.extension().string();
  for (auto& c : ext)
    if (c >= 'A' && c <= 'Z') c = static_cast<char>(c - 'A' + 'a');
  return ext;
}

std::uint32_t le32(std::span<const std::uint8_t> b, std::size_t at) {
  return std::uint32_t{b[at]} | std::uint32_t{b[at + 1]} << 8 | std::uint32_t{b[at + 2]} << 16 |
         std::uint32_t{b[at + 3]} << 24;
}
std::uint16_t le16(std::span<const std::uint8_t> b, std::size_t at) {
  return static_cast<std::uint16_t>(b[at] | b[at + 1] << 8);
}

// The record types of version 1 a recording file may hold (docs/protocol.md §7).
bool known_file_type(std::uint16_t type) {
  using rt = protocol::record_type;
  switch (static_cast<rt>(type)) {
    case rt::end:
    case rt::stats:
    case rt::descriptor:
    case rt::knots:
    case rt::sync:
    case rt::gap:
    case rt::drop:
    case rt::skip:
    case rt::time:
    case rt::device_event:
    case rt::parameters:
    case rt::analog_setup:
    case rt::analog:
    case rt::index: return true;
    default: return false;
  }
}

// Bytes checksummed at most while looking for a record inside an incomplete tail (a hostile
// file could otherwise make the search quadratic); past it the tail counts as a cut.
constexpr std::uint64_t k_tail_scan_budget = std::uint64_t{1} << 26;

// A file that does not end on a record boundary: the bytes from `from` on are either the
// beginning of one record, cut short, or a record whose length field was damaged so that it
// claims more bytes than the file has, followed by the rest of the file. A cut record holds no
// complete record (a known type, a length that fits, and its CRC); the rest of a file does.
// Returns where the first such record starts.
std::optional<std::uint64_t> complete_record_after(std::span<const std::uint8_t> file, std::uint64_t from) {
  constexpr std::size_t header = 8, trailer = 4;
  std::uint64_t budget = k_tail_scan_budget;
  for (auto p = static_cast<std::size_t>(from) + 1; p + header + trailer <= file.size(); ++p) {
    if ((le16(file, p + 2) & ~std::uint16_t{1}) != 0 || !known_file_type(le16(file, p))) continue;
    const std::uint64_t length = le32(file, p + 4);
    if (length > file.size() - p - header - trailer) continue;
    if (header + length > budget) return std::nullopt;
    budget -= header + length;
    const auto n = static_cast<std::size_t>(header + length);
    if (protocol::crc32c(file.subspan(p, n)) == le32(file, p + n)) return p;
  }
  return std::nullopt;
}

// "cut short at byte N: <why>" (no frame count).
std::string cut_where(const recording_cut& c) {
  std::string s = "cut short at byte " + std::to_string(c.at_byte) + ": ";
  if (c.discarded_bytes > 0)
    return s + "the last " + std::to_string(c.discarded_bytes) +
           " bytes are an incomplete record (the writer crashed or the disk filled up)";
  return s + "the session has no END record (its recorder or daemon stopped before closing it)";
}

}  // namespace

std::string recording_cut::describe() const {
  return cut_where(*this) + "; " + std::to_string(frames) + " frames recovered";
}

const char* recording_kind_name(recording_kind k) {
  switch (k) {
    case recording_kind::unknown: return "unknown";
    case recording_kind::c3d: return "C3D";
    case recording_kind::trc: return "TRC";
    case recording_kind::knotstream: return "knotstream recording";
  }
  return "unknown";
}

recording_kind sniff_recording(std::span<const std::uint8_t> head) {
  if (starts_with(head, k_ksr_magic)) return recording_kind::knotstream;
  if (starts_with(head, k_trc_magic)) return recording_kind::trc;
  // C3D header word 1: byte 0 the first parameter block (≥ 2, after the header block), byte 1
  // the key 0x50 ('P').
  if (head.size() >= 2 && head[1] == 0x50 && head[0] >= 2) return recording_kind::c3d;
  return recording_kind::unknown;
}

result<trajectory> decode_knotstream_recording(std::span<const std::uint8_t> file,
                                               std::optional<recording_cut>* cut) {
  if (cut != nullptr) cut->reset();
  if (!starts_with(file, k_ksr_magic)) return make_error("not a knotstream recording (no KNSTREC magic)", 0);
  if (file.size() < protocol::k_file_header_size)
    return make_error("knotstream recording cut short inside its 16-byte header", file.size());
  const auto header = protocol::check_file_header(file.first(protocol::k_file_header_size));
  if (!header) return header.err();

  const protocol::recording_contents contents = protocol::read_recording(file);
  const std::uint64_t complete = file.size() - contents.discarded_bytes;
  // The error's offset is where the bad record starts: every byte before it is good. Bad bytes
  // in the middle of a file are an error, not a cut: replaying around them would mislead.
  if (contents.failure)
    return make_error("corrupt knotstream recording: " + contents.failure->describe() + ", in the record at byte " +
                          std::to_string(complete) + "; " + std::to_string(contents.discarded_bytes) +
                          " bytes from there on are unreadable",
                      complete);
  // Version 1 only, where a record's length stands at a fixed place. (In version 2 the reader
  // itself tells a block length damaged into running past the end from a cut, spec §9.5.)
  if (contents.discarded_bytes > 0 && *header == 1) {
    if (const auto next = complete_record_after(file, complete))
      return make_error("corrupt knotstream recording: the record at byte " + std::to_string(complete) + " claims " +
                            std::to_string(le32(file, static_cast<std::size_t>(complete) + 4)) +
                            " body bytes, past the end of the file, yet a complete record starts at byte " +
                            std::to_string(*next) + " (a damaged length, not a cut); " +
                            std::to_string(contents.discarded_bytes) + " bytes from there on are unreadable",
                        complete);
  }

  session::sample_decoder decoder;
  std::vector<session::decoded_frame> frames;
  std::optional<protocol::descriptor> desc;
  session::trial_records trial;  // what the session says of the trial beyond its samples
  bool ended = false;  // the last session in the file has its END
  for (const auto& r : contents.records) {
    if (const auto* d = std::get_if<protocol::descriptor>(&r.body)) {
      ended = false;
      if (!desc) {
        desc = *d;
      } else if (d->session != desc->session) {
        // Its daemon was restarted under the recorder: two sessions, each numbering its frames on
        // its own, are not one trajectory (and the first has no END).
        return make_error("knotstream recording spans more than one session (another starts at the DESCRIPTOR at "
                          "seq " + std::to_string(d->seq) + ", its daemon restarted under the recorder): replay "
                          "plays one session; knotstream decode --session K writes each");
      } else if (d->labels != desc->labels || d->rate_hz != desc->rate_hz) {
        return make_error("knotstream recording holds a second session with other markers or rate (DESCRIPTOR seq " +
                          std::to_string(d->seq) + "): replay plays one session");
      }
    }
    if (std::holds_alternative<protocol::end>(r.body)) ended = true;
    trial.on_record(r);
    if (auto res = decoder.on_record(r, frames); !res)
      return make_error("knotstream recording: the codec rejects a record: " + res.err().message);
  }
  if (!desc) return make_error("knotstream recording without a DESCRIPTOR record: no session in it");
  // A whole file: the END made every frame final. A file cut short keeps only the frames that
  // were final before the cut (the codec's latency bound had passed): the frames after them
  // would be reconstructed from fewer knots than the whole file has, so they would differ.
  const bool whole = ended && contents.discarded_bytes == 0;
  if (whole) decoder.finish(frames);

  trajectory t;
  t.labels = desc->labels;
  t.rate_hz = desc->rate_hz;
  t.first_frame = static_cast<std::int64_t>(desc->first_frame);
  t.original_units = "mm";
  std::uint64_t end = desc->first_frame;
  for (const auto& f : frames)
    if (f.frame >= desc->first_frame) end = std::max(end, f.frame + 1);
  const std::uint64_t rows = end - desc->first_frame;
  std::optional<recording_cut> c;
  if (!whole) c = recording_cut{complete, contents.discarded_bytes, rows};
  if (rows == 0) {
    if (c) return make_error("knotstream recording " + cut_where(*c) + "; no frame is complete before it", complete);
    return make_error("knotstream recording holds no frames");
  }
  if (c && cut == nullptr)
    return make_error("knotstream recording " + cut_where(*c) + "; the " + std::to_string(rows) +
                          " frames before it are complete, but this reader takes only whole files",
                      complete);
  if (!t.labels.empty() && rows > k_max_samples / t.labels.size())
    return make_error("knotstream recording spans " + std::to_string(rows) + " frames of " +
                      std::to_string(t.labels.size()) + " markers: too long to replay from memory");
  t.resize(static_cast<std::size_t>(rows));
  if (auto ok = trial.apply(*desc, t); !ok) return make_error("knotstream recording: " + ok.err().message);
  // A session of zero channels carries analog data alone (an EMG file); without it, nothing.
  if (t.labels.empty() && t.analog.channel_count() == 0) return make_error("knotstream recording holds no channels");
  for (const auto& f : frames) {
    if (f.frame < desc->first_frame) continue;
    const auto row = static_cast<std::size_t>(f.frame - desc->first_frame);
    const std::size_t n = std::min({t.marker_count(), f.valid.size(), f.positions_mm.size()});
    for (std::size_t m = 0; m < n; ++m) {
      if (!f.valid[m]) continue;
      t.positions_mm[t.index(row, m)] = f.positions_mm[m];
      t.valid[t.index(row, m)] = 1;
    }
  }
  if (cut != nullptr) *cut = c;
  return t;
}

result<trajectory> load_replay_recording(const std::filesystem::path& path, std::optional<recording_cut>* cut) {
  if (cut != nullptr) cut->reset();
  auto bytes = formats::read_file(path);
  if (!bytes) return bytes.err();
  recording_kind kind = sniff_recording(*bytes);
  if (kind == recording_kind::unknown) {
    const std::string ext = lower_extension(path);
    if (ext == ".c3d") kind = recording_kind::c3d;
    if (ext == ".trc") kind = recording_kind::trc;
    if (ext == ".ksr") kind = recording_kind::knotstream;
  }
  auto named = [&](const error& e) { return error{path.string() + ": " + e.message, e.offset}; };
  switch (kind) {
    case recording_kind::knotstream: {
      auto t = decode_knotstream_recording(*bytes, cut);
      if (!t) return named(t.err());
      return t;
    }
    case recording_kind::c3d: {
      auto r = formats::read_c3d(*bytes);
      if (!r) return named(r.err());
      return std::move(r->points);
    }
    case recording_kind::trc: {
      auto r = formats::read_trc({reinterpret_cast<const char*>(bytes->data()), bytes->size()});
      if (!r) return named(r.err());
      return std::move(r->points);
    }
    case recording_kind::unknown: break;
  }
  return make_error(path.string() + ": not a recording replay can play (C3D, TRC or knotstream recording .ksr)");
}

}  // namespace knotstream::drivers
