// A recording of docs/test-vectors/ with the records of docs/protocol.md §4.12.1 and §4.21-4.23
// added, for decode_recording.py (a reader written from the spec) to read:
//
//   with_analog IN.ksr OUT.ksr
//
// writes OUT.ksr in IN.ksr's file version with the same records, except that the DESCRIPTOR has a
// channel table (units = 2: the first half of the channels markers in mm, the others angles in
// deg, each bounded by the codec's bound with scale exponent 0, so the samples decode as in IN),
// a PARAMETERS and an ANALOG_SETUP follow it, and an ANALOG after each KNOTS covers its frames (in
// turn int16, unsigned and float numbers: the three codings). Later sequence numbers move up by
// the records added. Exit 0 on success, 1 with a message otherwise.
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "knotstream/protocol/recording.hpp"

using namespace knotstream::protocol;

namespace {

constexpr std::uint16_t k_analog_channels = 2;
constexpr std::uint32_t k_samples_per_frame = 4;

analog_setup make_setup() {
  analog_setup s;
  s.rate_hz = 0;  // set from the DESCRIPTOR
  s.samples_per_frame = k_samples_per_frame;
  s.general_scale = 1;
  s.channels = {{"Fz", "Force plate 1", "N", 0.5, 2048}, {"EMG1", "", "V", 0.001, 0}};
  return s;
}

std::vector<float> numbers(std::uint64_t begin, std::uint64_t frames, int coding) {
  std::vector<float> v;
  for (std::uint64_t s = begin * k_samples_per_frame; s < (begin + frames) * k_samples_per_frame; ++s)
    for (std::uint16_t c = 0; c < k_analog_channels; ++c) {
      const double x = 1000 * std::sin(0.05 * double(s) + c);
      v.push_back(coding == 1 ? float(std::lround(x)) : coding == 2 ? float(std::lround(x + 40000)) : float(x / 7));
    }
  return v;
}

int run(const char* in_path, const char* out_path) {
  std::ifstream in(in_path, std::ios::binary);
  const std::vector<std::uint8_t> file{std::istreambuf_iterator<char>(in), {}};
  const auto version = check_file_header(file);
  if (!version) return std::fprintf(stderr, "%s: %s\n", in_path, version.err().message.c_str()), 1;
  const auto c = read_recording(file);
  if (c.failure) return std::fprintf(stderr, "%s: %s\n", in_path, c.failure->describe().c_str()), 1;

  // Seek points every second, as the vectors were written (test_vectors.sh: --sync-interval 1s).
  recording_writer writer(recording_options{.version = *version, .seek_interval_s = 1});
  std::vector<std::uint8_t> out;
  writer.begin(out);
  std::uint64_t shift = 0;  // records added so far
  int coding = 0;
  const auto put = [&](message m) {
    std::visit(
        [shift](auto& r) {
          if constexpr (requires { r.seq; }) r.seq += shift;
          if constexpr (requires { r.seq_begin; }) {
            r.seq_begin += shift;
            r.seq_end += shift;
          }
        },
        m);
    auto ok = writer.append(m, out);
    if (!ok) std::fprintf(stderr, "%s: %s\n", to_string(type_of(m)), ok.err().describe().c_str());
    return ok.ok();
  };
  for (const auto& r : c.records) {
    if (std::holds_alternative<index>(r.body)) continue;  // a new one is written at the end
    message m = r.body;
    if (auto* d = std::get_if<descriptor>(&m)) {
      d->position_units = units::per_channel;
      for (std::size_t i = 0; i < d->labels.size(); ++i)
        d->channels.push_back(2 * i < d->labels.size() ? channel_info{knotstream::channel_kind::marker, "mm", d->error_bound_mm, 0}
                                                       : channel_info{knotstream::channel_kind::angle, "deg", d->error_bound_mm, 0});
      const std::uint64_t seq = d->seq;
      analog_setup s = make_setup();
      s.rate_hz = d->rate_hz * k_samples_per_frame;
      if (!put(m)) return 1;
      parameters p{seq + 1, 1, 84, {}};
      for (int i = 0; i < 512; ++i) p.section.push_back(static_cast<std::uint8_t>(i % 7 == 0 ? i : 0));
      s.seq = seq + 2;
      if (!put(p) || !put(s)) return 1;
      shift += 2;
      continue;
    }
    if (!put(m)) return 1;
    if (const auto* k = std::get_if<knots>(&r.body); k && k->frame_end > k->frame_begin) {
      const std::uint64_t frames = k->frame_end - k->frame_begin;
      analog a{k->seq + 1, k->frame_begin, k->frame_end, numbers(k->frame_begin, frames, coding), k_analog_channels};
      coding = (coding + 1) % 3;
      if (!put(a)) return 1;
      ++shift;
    }
  }
  if (auto ok = writer.finish(out); !ok) return std::fprintf(stderr, "INDEX: %s\n", ok.err().describe().c_str()), 1;
  std::ofstream(out_path, std::ios::binary).write(reinterpret_cast<const char*>(out.data()), std::streamsize(out.size()));
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 3) {
    std::fprintf(stderr, "usage: with_analog IN.ksr OUT.ksr\n");
    return 2;
  }
  return run(argv[1], argv[2]);
}
