#include "knotstream/drivers/replay_file.hpp"

#include <algorithm>
#include <optional>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

#include "knotstream/client/sample_decoder.hpp"
#include "knotstream/formats/c3d.hpp"
#include "knotstream/formats/load.hpp"
#include "knotstream/formats/trc.hpp"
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


}  // namespace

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

result<trajectory> decode_knotstream_recording(std::span<const std::uint8_t> file) {
  if (!starts_with(file, k_ksr_magic)) return make_error("not a knotstream recording (no KNSTREC magic)", 0);
  if (file.size() < protocol::k_file_header_size)
    return make_error("knotstream recording cut short inside its 16-byte header", file.size());
  if (auto h = protocol::check_file_header(file.first(protocol::k_file_header_size)); !h) return h.err();

  const protocol::recording_contents contents = protocol::read_recording(file);
  // The records before a corruption are valid, but a replay of half a recording that says
  // nothing would mislead: refuse with where it broke.
  const std::uint64_t complete = file.size() - contents.discarded_bytes;
  // The error's offset is where the bad record starts: every byte before it is good.
  if (contents.failure)
    return make_error("corrupt knotstream recording: " + contents.failure->describe() + ", in the record at byte " +
                          std::to_string(complete) + "; " + std::to_string(contents.discarded_bytes) +
                          " bytes from there on are unreadable",
                      complete);
  if (contents.discarded_bytes > 0)
    return make_error("knotstream recording cut short: the last " + std::to_string(contents.discarded_bytes) +
                          " bytes are an incomplete record (the writer crashed or the disk filled up)",
                      complete);

  client::sample_decoder decoder;
  std::vector<client::decoded_frame> frames;
  std::optional<protocol::descriptor> desc;
  for (const auto& r : contents.records) {
    if (const auto* d = std::get_if<protocol::descriptor>(&r.body)) {
      if (!desc) {
        desc = *d;
      } else if (d->labels != desc->labels || d->rate_hz != desc->rate_hz) {
        return make_error("knotstream recording holds a second session with other markers or rate (DESCRIPTOR seq " +
                          std::to_string(d->seq) + "): replay plays one session");
      }
    }
    if (auto res = decoder.on_record(r, frames); !res)
      return make_error("knotstream recording: the codec rejects a record: " + res.err().message);
  }
  if (!desc) return make_error("knotstream recording without a DESCRIPTOR record: no session in it");
  decoder.finish(frames);

  trajectory t;
  t.labels = desc->labels;
  t.rate_hz = desc->rate_hz;
  t.first_frame = static_cast<std::int64_t>(desc->first_frame);
  t.original_units = "mm";
  std::uint64_t end = desc->first_frame;
  for (const auto& f : frames)
    if (f.frame >= desc->first_frame) end = std::max(end, f.frame + 1);
  const std::uint64_t rows = end - desc->first_frame;
  if (rows == 0 || t.labels.empty()) return make_error("knotstream recording holds no frames");
  if (rows > k_max_samples / t.labels.size())
    return make_error("knotstream recording spans " + std::to_string(rows) + " frames of " +
                      std::to_string(t.labels.size()) + " markers: too long to replay from memory");
  t.resize(static_cast<std::size_t>(rows));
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
  return t;
}

result<trajectory> load_replay_recording(const std::filesystem::path& path) {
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
      auto t = decode_knotstream_recording(*bytes);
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
