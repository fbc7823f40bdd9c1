// The `knotstream` tool as a black box: `info` on recordings that `compress` made from corpus
// files (its figures equal what compress and decode report), on damaged copies (a defined exit
// code and a clear message), and `record`, `stats` and `tail` against a real knotstreamd on
// loopback replaying a corpus recording.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <cctype>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <optional>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "knotstream/formats/c3d.hpp"
#include "knotstream/test/corpus.hpp"
#include "knotstream/test/files.hpp"
#include "knotstream/test/daemon_process.hpp"
#include "knotstream/test/process.hpp"
#include "knotstream/test/wait.hpp"
#include "knotstream/test/trial_check.hpp"
#include "tool_runner.hpp"

namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;
using namespace std::chrono_literals;
using knotstream::test::child_process;

const std::string k_tool = KNOTSTREAM_TOOL_PATH;
const std::string k_daemon = KNOTSTREAMD_PATH;

using knotstream::test::read_text;
using knotstream::test::temp_dir;
using knotstream::test::wait_until;

using knotstream::test::tools::parse_json;
using knotstream::test::tools::run_result;

run_result run_tool(const temp_dir& dir, std::vector<std::string> args, std::chrono::milliseconds limit = 60s) {
  return knotstream::test::tools::run_tool(k_tool, dir, std::move(args), limit);
}

// The first integer after `key` in `text` (e.g. "knots " in "knots 1234  records 56").
std::optional<std::uint64_t> number_after(const std::string& text, const std::string& key) {
  const auto at = text.find(key);
  if (at == std::string::npos) return std::nullopt;
  std::size_t p = at + key.size();
  while (p < text.size() && text[p] == ' ') ++p;
  std::size_t e = p;
  while (e < text.size() && std::isdigit(static_cast<unsigned char>(text[e]))) ++e;
  if (e == p) return std::nullopt;
  return std::stoull(text.substr(p, e - p));
}

// The ratio pair a tool printed after "ratio" ("ratio 52.1x (payload 61.3x)", info's "ratio:   52.1x
// (payload 61.3x)"), or "" if none.
std::string ratio_text(const std::string& text) {
  auto at = text.find("ratio");
  while (at != std::string::npos && at + 5 < text.size() && text[at + 5] != ':' && text[at + 5] != ' ') {
    at = text.find("ratio", at + 1);
  }
  if (at == std::string::npos) return {};
  at += 5;
  while (at < text.size() && (text[at] == ':' || text[at] == ' ')) ++at;
  const auto end = text.find(')', at);
  return end == std::string::npos ? std::string() : text.substr(at, end + 1 - at);
}

std::string one_decimal(double v) {
  char buf[48];
  std::snprintf(buf, sizeof buf, "%.1fx", v);
  return buf;
}

std::vector<std::string> labels_of(const json& info) {
  std::vector<std::string> out;
  for (const auto& m : info["markers"]) out.push_back(m["label"].get<std::string>());
  return out;
}

std::uint64_t valid_samples_of(const json& info) {
  std::uint64_t n = 0;
  for (const auto& m : info["markers"]) n += m["valid"].get<std::uint64_t>();
  return n;
}

void copy_prefix(const fs::path& from, const fs::path& to, std::uint64_t bytes) {
  fs::copy_file(from, to, fs::copy_options::overwrite_existing);
  fs::resize_file(to, bytes);
}

// A few corpus recordings that differ: gaps, rates (50, 65.036, 240, 250 Hz), TRC, metres.
std::vector<fs::path> sample_of_corpus() {
  std::vector<fs::path> out{knotstream::test::bundled_recording()};
  for (const char* name : {"Eb015pi.c3d", "Dance1.c3d", "Walking_Hybrid_2.c3d", "SprintMotion.trc",
                           "kinematics_tennis_serve_nan.c3d", "BTS.c3d"}) {
    out.push_back(knotstream::test::corpus_dir() / name);
  }
  return out;
}

// Every tool reads both file versions; `convert` turns a version 1 recording into version 2 with
// the same samples (and back, while no SYNC has been written bare), and the CSV decodes agree
// byte for byte.
TEST(Convert, Version1RecordingBecomesVersion2WithTheSameSamples) {
  temp_dir dir("convert-ksr");
  const fs::path source = fs::path(KNOTSTREAM_SOURCE_DIR) / "sim/data/Capture0002.c3d";
  const std::string v1 = dir / "v1.ksr", v2 = dir / "v2.ksr", back = dir / "back.ksr";
  ASSERT_EQ(run_tool(dir, {"compress", source.string(), "-o", v1, "--file-version", "1", "--sync-interval", "1s", "-q"})
                .exit_code, 0);
  const auto c = run_tool(dir, {"convert", v1, v2});
  ASSERT_EQ(c.exit_code, 0) << c.out << c.err;
  EXPECT_NE(c.out.find("same samples"), std::string::npos) << c.out;
  const auto i1 = parse_json(run_tool(dir, {"info", v1, "--json"}));
  const auto i2 = parse_json(run_tool(dir, {"info", v2, "--json"}));
  // Version 2 frames the session's records in fewer bytes; the analog data and parameters are
  // zstd blocks of the same size in both.
  const auto trial_bytes = [](const json& i) {
    double n = 0;
    for (const char* t : {"PARAMETERS", "ANALOG_SETUP", "ANALOG"}) n += i["details"]["bytes_by_type"].value(t, 0.0);
    return n;
  };
  EXPECT_GT(trial_bytes(i1), 0.0);
  EXPECT_LT(double(fs::file_size(v2)) - trial_bytes(i2), (double(fs::file_size(v1)) - trial_bytes(i1)) * 2 / 3);
  EXPECT_EQ(i1["details"]["format_version"], 1);
  EXPECT_EQ(i2["details"]["format_version"], 2);
  EXPECT_EQ(i1["frames"], i2["frames"]);
  EXPECT_EQ(i1["details"]["records_by_type"]["KNOTS"], i2["details"]["records_by_type"]["KNOTS"]);
  // The bytes by type add up to the file.
  std::uint64_t sum = 0;
  for (const auto& [type, n] : i2["details"]["bytes_by_type"].items()) sum += n.get<std::uint64_t>();
  EXPECT_EQ(sum, fs::file_size(v2));
  const std::string csv1 = dir / "v1.csv", csv2 = dir / "v2.csv";
  ASSERT_EQ(run_tool(dir, {"decode", v1, "-o", csv1}).exit_code, 0);
  ASSERT_EQ(run_tool(dir, {"decode", v2, "-o", csv2}).exit_code, 0);
  EXPECT_EQ(read_text(csv1), read_text(csv2));
  // The analog data and the parameter section came through: the same records, the same bytes,
  // and a decode of the converted file to C3D holds the original's analog numbers bit for bit
  // and its FORCE_PLATFORM group.
  EXPECT_EQ(i1["details"]["records_by_type"]["ANALOG"], i2["details"]["records_by_type"]["ANALOG"]);
  EXPECT_EQ(i1["details"]["records_by_type"]["PARAMETERS"], 1);
  EXPECT_EQ(i2["details"]["records_by_type"]["PARAMETERS"], 1);
  EXPECT_EQ(i1["details"]["records_by_type"]["ANALOG_SETUP"], i2["details"]["records_by_type"]["ANALOG_SETUP"]);
  EXPECT_GT(trial_bytes(i2), 0.0);
  const std::string c3d = dir / "v2.c3d";
  ASSERT_EQ(run_tool(dir, {"decode", v2, "-o", c3d}).exit_code, 0);
  {
    const auto before = knotstream::formats::read_c3d(knotstream::test::read_bytes(source));
    const auto after = knotstream::formats::read_c3d(knotstream::test::read_bytes(c3d));
    ASSERT_TRUE(before.ok() && after.ok());
    ASSERT_EQ(before->points.analog.labels.size(), 16u);
    knotstream::test::expect_same_analog(before->points.analog, after->points.analog);
    ASSERT_NE(before->info.group("FORCE_PLATFORM"), nullptr);
    EXPECT_NE(after->info.group("FORCE_PLATFORM"), nullptr);
  }
  // Back to version 1: refused, since the version 2 file wrote most SYNCs bare and a version 1
  // reader needs every state; the message says so.
  const auto b = run_tool(dir, {"convert", v2, back, "--file-version", "1"});
  EXPECT_NE(b.exit_code, 0);
  EXPECT_NE(b.err.find("bare SYNC"), std::string::npos) << b.err;
  // A .ksr converts to .ksr only.
  EXPECT_NE(run_tool(dir, {"convert", v1, std::string(dir / "x.c3d")}).exit_code, 0);
}

TEST(Info, ARecordingMadeByCompressShowsWhatCompressAndDecodeReport) {
  KNOTSTREAM_REQUIRE_CORPUS();
  knotstream::test::watchdog w(240s, "Info.ARecordingMadeByCompress...");
  temp_dir dir("info");
  for (const auto& source : sample_of_corpus()) {
    SCOPED_TRACE(source.string());
    const std::string ksr = dir / "out.ksr";
    const auto c = run_tool(dir, {"compress", source.string(), "-o", ksr, "--err", "5mm"});
    ASSERT_EQ(c.exit_code, 0) << c.out << c.err;
    const auto knots = number_after(c.out, "knots "), records = number_after(c.out, "records "),
               syncs = number_after(c.out, "syncs "), gaps = number_after(c.out, "gaps ");
    ASSERT_TRUE(knots && records && syncs && gaps) << c.out;
    auto src = parse_json(run_tool(dir, {"info", source.string(), "--json"}));

    const auto r = run_tool(dir, {"info", ksr, "--json"});
    ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
    auto j = parse_json(r);
    auto& d = j["details"];
    EXPECT_EQ(j["format"], "knotstream recording");
    EXPECT_EQ(d["knots"].get<std::uint64_t>(), *knots);
    EXPECT_GT(*knots, 0u);
    EXPECT_EQ(d["records_by_type"]["SYNC"].get<std::uint64_t>(), *syncs);
    EXPECT_EQ(d["records_by_type"].value("GAP", 0u), *gaps);
    EXPECT_EQ(d["gaps"].get<std::uint64_t>(), *gaps);
    EXPECT_EQ(j["gap_list"].size(), *gaps);
    EXPECT_EQ(d["records_by_type"]["DESCRIPTOR"], 1);
    EXPECT_EQ(d["records_by_type"]["END"], 1);
    EXPECT_FALSE(d["records_by_type"].contains("INDEX")) << "compress writes no INDEX";
    // compress counts the session records; the file holds exactly those.
    EXPECT_EQ(d["records"].get<std::uint64_t>(), *records);
    EXPECT_EQ(d["file_bytes"].get<std::uint64_t>(), fs::file_size(ksr));
    EXPECT_NE(c.out.find(std::to_string(fs::file_size(ksr)) + " bytes written"), std::string::npos) << c.out;
    EXPECT_EQ(d["ending"], "clean");
    EXPECT_EQ(j["complete"], true);
    EXPECT_EQ(d["discarded_bytes"], 0);
    EXPECT_EQ(d["error_bound_mm"].get<double>(), 5.0);
    EXPECT_EQ(d["codec_version"], 3);  // the current codec version, written by default
    EXPECT_EQ(d["spline_kind"], "hermite_stream");
    EXPECT_GT(d["position_step_mm"].get<double>(), 0.0);
    EXPECT_EQ(d["source_serial"], source.filename().string());
    // A version 2 file keeps the state of its seek points only (the first SYNC is bare: the
    // DESCRIPTOR starts a fresh decoder), at most one per 10 s --sync-interval.
    EXPECT_EQ(d["format_version"], 2);
    EXPECT_LT(d["sync_points"].get<std::uint64_t>(), *syncs);
    EXPECT_LE(d["sync_points"].get<std::uint64_t>(), src["duration_s"].get<double>() / 10.0 + 1.0);
    EXPECT_EQ(d["end_reason"], "source ended");
    EXPECT_EQ(d["end_knot_records"], d["records_by_type"]["KNOTS"]);
    EXPECT_EQ(d["end_frames_in"], src["frames"]);
    EXPECT_EQ(d["session"].get<std::string>().size(), 32u);

    // The same frames, markers and rate as the source.
    EXPECT_EQ(j["frames"], src["frames"]);
    EXPECT_EQ(d["frames_complete"], src["frames"]);
    EXPECT_EQ(j["marker_count"], src["marker_count"]);
    EXPECT_NEAR(j["rate_hz"].get<double>(), src["rate_hz"].get<double>(), 1e-9);
    EXPECT_EQ(labels_of(j), labels_of(src));

    // What decode reconstructs: records, frames, valid samples.
    const auto dec = run_tool(dir, {"decode", ksr, "-o", dir / "out.csv"});
    ASSERT_EQ(dec.exit_code, 0) << dec.out << dec.err;
    EXPECT_EQ(number_after(dec.out, ksr + ":"), d["records"].get<std::uint64_t>()) << dec.out;
    EXPECT_EQ(number_after(dec.out, "-> "), j["frames"].get<std::uint64_t>()) << dec.out;
    EXPECT_EQ(number_after(dec.out, "Hz, "), valid_samples_of(j)) << dec.out;

    // Text: every label, the codec, the ending.
    const auto t = run_tool(dir, {"info", ksr});
    ASSERT_EQ(t.exit_code, 0) << t.err;
    for (const auto& l : labels_of(src)) EXPECT_NE(t.out.find(l), std::string::npos) << l;
    EXPECT_NE(t.out.find("knotstream recording"), std::string::npos);
    EXPECT_NE(t.out.find("hermite_stream"), std::string::npos);
    EXPECT_NE(t.out.find("clean"), std::string::npos);
  }
}

// One ratio (docs/protocol.md §9.9): compress, info (text and JSON) and report print the same
// figures for the same file, and they are raw float32 xyz (the source's frames x markers x 12)
// over the file's size and over its knot payload.
TEST(Ratio, CompressInfoAndReportPrintTheSameRatioOfTheFileSize) {
  KNOTSTREAM_REQUIRE_CORPUS();
  knotstream::test::watchdog w(120s, "Ratio.CompressInfoAndReport...");
  temp_dir dir("ratio");
  const auto source = knotstream::test::corpus_dir() / "kinematics_tennis_serve_nan.c3d";
  const std::string ksr = dir / "out.ksr";
  const auto c = run_tool(dir, {"compress", source.string(), "-o", ksr, "--err", "0.5cm"});
  ASSERT_EQ(c.exit_code, 0) << c.out << c.err;
  const auto src = parse_json(run_tool(dir, {"info", source.string(), "--json"}));
  const double raw = src["frames"].get<double>() * src["marker_count"].get<double>() * 12.0;
  const double file = double(fs::file_size(ksr));

  const auto text = run_tool(dir, {"info", ksr});
  ASSERT_EQ(text.exit_code, 0) << text.out << text.err;
  const auto j = parse_json(run_tool(dir, {"info", ksr, "--json"}));
  const double payload = j["details"]["knot_payload_bytes"].get<double>();
  ASSERT_GT(payload, 0.0);
  // A file holds the source's analog channels too (none in this one): the base of the file's
  // ratio is the whole trial as float32, the payload's the xyz alone.
  const double analog = src["frames"].get<double>() * src["details"]["analog_values_per_frame"].get<double>() * 4;
  EXPECT_EQ(j["ratio"]["raw_bytes"].get<double>(), raw);
  EXPECT_EQ(j["ratio"]["analog_raw_bytes"].get<double>(), analog);
  EXPECT_EQ(j["ratio"]["stored_bytes"].get<double>(), file);
  EXPECT_DOUBLE_EQ(j["ratio"]["stored"].get<double>(), (raw + analog) / file);
  EXPECT_DOUBLE_EQ(j["ratio"]["payload"].get<double>(), raw / payload);
  const std::string expected = one_decimal((raw + analog) / file) + " (payload " + one_decimal(raw / payload) + ")";
  EXPECT_EQ(ratio_text(c.out), expected) << c.out;
  EXPECT_EQ(ratio_text(text.out), expected) << text.out;

  // report's stream column is that file: the same bytes, the same ratios.
  const auto rep = run_tool(dir, {"report", source.string(), "--err", "0.5cm", "--no-sync", "--json"});
  ASSERT_EQ(rep.exit_code, 0) << rep.err;
  const auto b = parse_json(rep)["files"][0]["bounds"][0];
  EXPECT_EQ(b["stream"]["file_bytes"].get<double>(), file);
  EXPECT_EQ(b["stream"]["payload_bytes"].get<double>(), payload);
  EXPECT_DOUBLE_EQ(b["stream"]["ratio"].get<double>(), (raw + analog) / file);
  EXPECT_DOUBLE_EQ(b["stream"]["payload_ratio"].get<double>(), raw / payload);
}

TEST(Info, ADamagedRecordingIsDescribedUpToTheDamageAndExitsFour) {
  knotstream::test::watchdog w(120s, "Info.ADamagedRecording...");
  temp_dir dir("damaged");
  const std::string whole = dir / "whole.ksr";
  ASSERT_EQ(run_tool(dir, {"compress", knotstream::test::bundled_recording().string(), "-o", whole, "--err", "2mm",
                           "--sync-interval", "250ms", "-q"})
                .exit_code,
            0);
  auto full = parse_json(run_tool(dir, {"info", whole, "--json"}));
  const auto size = fs::file_size(whole);
  auto& syncs = full["sync_point_list"];
  ASSERT_GE(syncs.size(), 3u);

  {  // Cut in the middle of a record (one byte after the third SYNC starts).
    SCOPED_TRACE("cut inside a record");
    const std::string cut = dir / "cut.ksr";
    const std::uint64_t at = syncs[2]["offset"].get<std::uint64_t>() + 1;
    copy_prefix(whole, cut, at);
    const auto r = run_tool(dir, {"info", cut, "--json"});
    EXPECT_EQ(r.exit_code, 4) << r.err;
    EXPECT_NE(r.err.find("incomplete recording: truncated"), std::string::npos) << r.err;
    auto j = parse_json(r);
    EXPECT_EQ(j["complete"], false);
    EXPECT_EQ(j["details"]["ending"], "truncated");
    EXPECT_EQ(j["details"]["complete_bytes"], syncs[2]["offset"]);
    EXPECT_EQ(j["details"]["discarded_bytes"], 1);
    EXPECT_EQ(j["details"]["file_bytes"], at);
    EXPECT_EQ(j["sync_point_list"].size(), 2u);
    EXPECT_LT(j["frames"].get<std::uint64_t>(), full["frames"].get<std::uint64_t>());
    EXPECT_LE(j["details"]["frames_complete"].get<std::uint64_t>(), j["frames"].get<std::uint64_t>());
    EXPECT_LT(j["details"]["knots"].get<std::uint64_t>(), full["details"]["knots"].get<std::uint64_t>());
    EXPECT_GT(j["details"]["knots"].get<std::uint64_t>(), 0u);
    EXPECT_EQ(labels_of(j), labels_of(full));
    // Text mode says it too, on standard output and standard error.
    const auto t = run_tool(dir, {"info", cut});
    EXPECT_EQ(t.exit_code, 4);
    EXPECT_NE(t.out.find("truncated"), std::string::npos) << t.out;
  }
  {  // Cut exactly at a record boundary: whole records, but no END.
    SCOPED_TRACE("cut at a record boundary");
    const std::string cut = dir / "boundary.ksr";
    copy_prefix(whole, cut, syncs[1]["offset"].get<std::uint64_t>());
    const auto r = run_tool(dir, {"info", cut, "--json"});
    EXPECT_EQ(r.exit_code, 4) << r.err;
    EXPECT_NE(r.err.find("no END record"), std::string::npos) << r.err;
    auto j = parse_json(r);
    EXPECT_EQ(j["details"]["ending"], "no_end");
    EXPECT_EQ(j["details"]["discarded_bytes"], 0);
    EXPECT_EQ(j["sync_point_list"].size(), 1u);
  }
  {  // A flipped byte inside a record: the CRC fails there.
    SCOPED_TRACE("corrupt byte");
    const std::string bad = dir / "bad.ksr";
    fs::copy_file(whole, bad, fs::copy_options::overwrite_existing);
    const std::uint64_t at = syncs[1]["offset"].get<std::uint64_t>() + 12;  // inside the SYNC's body
    {
      std::fstream f(bad, std::ios::in | std::ios::out | std::ios::binary);
      f.seekg(static_cast<std::streamoff>(at));
      char c = 0;
      f.read(&c, 1);
      c = static_cast<char>(c ^ 0x5A);
      f.seekp(static_cast<std::streamoff>(at));
      f.write(&c, 1);
    }
    const auto r = run_tool(dir, {"info", bad, "--json"});
    EXPECT_EQ(r.exit_code, 4) << r.err;
    EXPECT_NE(r.err.find("corrupt after byte " + syncs[1]["offset"].dump()), std::string::npos) << r.err;
    auto j = parse_json(r);
    EXPECT_EQ(j["details"]["ending"], "corrupt");
    EXPECT_EQ(j["details"]["complete_bytes"], syncs[1]["offset"]);
    EXPECT_EQ(j["details"]["discarded_bytes"].get<std::uint64_t>(), size - syncs[1]["offset"].get<std::uint64_t>());
  }
  {  // Cut inside the file header, and a file that is not a recording at all.
    const std::string tiny = dir / "tiny.ksr";
    copy_prefix(whole, tiny, 10);
    const auto r = run_tool(dir, {"info", tiny});
    EXPECT_EQ(r.exit_code, 4) << r.out << r.err;
    EXPECT_NE(r.err.find("truncated"), std::string::npos) << r.err;
    const std::string junk = dir / "junk.ksr";
    std::ofstream(junk) << "this is not a knotstream recording, only text long enough";
    const auto k = run_tool(dir, {"info", junk});
    EXPECT_EQ(k.exit_code, 4);  // exit_code::damaged_input: not a valid file of its format
    EXPECT_NE(k.err.find("not a knotstream recording"), std::string::npos) << k.err;
  }
  {  // Known by its header, whatever its name (the daemon's spool files are .knrec).
    const std::string other = dir / "session.bin";
    fs::copy_file(whole, other, fs::copy_options::overwrite_existing);
    const auto r = run_tool(dir, {"info", other, "--json"});
    EXPECT_EQ(r.exit_code, 0) << r.err;
    EXPECT_EQ(parse_json(r)["details"]["knots"], full["details"]["knots"]);
  }
}

// knotstreamd replaying a recording, on 127.0.0.1 and a free port, warnings and errors logged to
// dir/knotstreamd.log; killed at the end of the test.
knotstream::test::daemon_process live_daemon(const temp_dir& dir, std::vector<std::string> args) {
  args.insert(args.end(), {"--port", "0", "--log-level", "warn"});
  return knotstream::test::daemon_process(k_daemon, std::move(args), dir / "knotstreamd.log");
}

fs::path corpus_file(const char* name) { return knotstream::test::corpus_dir() / name; }

TEST(Live, RecordAndStatsAgreeWithTheSourceAndWithInfo) {
  KNOTSTREAM_REQUIRE_CORPUS();
  knotstream::test::watchdog w(120s, "Live.RecordAndStatsAgree...");
  temp_dir dir("live-record");
  // 541 frames at 240 Hz (2.3 s in real time), 73 markers, gappy.
  const auto source = corpus_file("Walking_Hybrid_2.c3d");
  auto src = parse_json(run_tool(dir, {"info", source.string(), "--json"}));
  const auto frames = src["frames"].get<std::uint64_t>();
  auto d = live_daemon(dir, {"--replay", source.string(), "--paced", "true", "--error-bound", "3mm"});
  ASSERT_FALSE(d.endpoint.empty()) << read_text(dir / "knotstreamd.log");

  const std::string rec = dir / "session.ksr";
  const auto r = run_tool(dir, {"record", d.endpoint, "-o", rec, "-q"}, 60s);
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  const auto info = run_tool(dir, {"info", rec, "--json"});
  ASSERT_EQ(info.exit_code, 0) << info.out << info.err;
  auto j = parse_json(info);
  auto& jd = j["details"];
  EXPECT_EQ(j["frames"].get<std::uint64_t>(), frames);
  EXPECT_EQ(labels_of(j), labels_of(src));
  EXPECT_EQ(jd["ending"], "clean");
  EXPECT_EQ(jd["index"], true) << "record closes its file with an INDEX";
  EXPECT_EQ(jd["error_bound_mm"].get<double>(), 3.0);
  EXPECT_EQ(jd["end_frames_in"].get<std::uint64_t>(), frames);
  // The recorder's summary counts knots (not KNOTS records), as info does.
  EXPECT_EQ(number_after(r.out, "), "), jd["knots"].get<std::uint64_t>()) << r.out;
  EXPECT_EQ(number_after(r.out, "knots in "), jd["records_by_type"]["KNOTS"].get<std::uint64_t>()) << r.out;
  EXPECT_NE(r.out.find(std::to_string(frames) + " frames x " + std::to_string(labels_of(src).size()) + " markers"),
            std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find(std::to_string(fs::file_size(rec)) + " bytes"), std::string::npos) << r.out;
  EXPECT_GT(jd["knots"].get<std::uint64_t>(), 0u);
  // The recorder's ratio is the file's, as info prints it.
  const auto info_text = run_tool(dir, {"info", rec});
  EXPECT_EQ(ratio_text(r.out), ratio_text(info_text.out)) << r.out << info_text.out;
  EXPECT_DOUBLE_EQ(j["ratio"]["stored"].get<double>(), double(frames * labels_of(src).size() * 12) / double(fs::file_size(rec)));

  // --append to a recording that already holds the END: nothing to wait for, the file unchanged.
  const auto size = fs::file_size(rec);
  const auto again = run_tool(dir, {"record", d.endpoint, "-o", rec, "--append", "-q"}, 30s);
  EXPECT_EQ(again.exit_code, 0) << again.out << again.err;
  EXPECT_NE(again.out.find("already complete"), std::string::npos) << again.out;
  EXPECT_EQ(fs::file_size(rec), size);

  // The source has ended; the daemon stays up: its counters are the whole session's.
  const auto s = run_tool(dir, {"stats", d.endpoint, "--json"}, 30s);
  ASSERT_EQ(s.exit_code, 0) << s.out << s.err;
  auto st = parse_json(s);
  EXPECT_EQ(st["frames_in"].get<double>(), double(frames));
  EXPECT_EQ(st["frames_dropped"].get<double>(), 0.0);
  EXPECT_EQ(st["knots_out"].get<double>(), jd["knots"].get<double>());
  EXPECT_EQ(st["knot_records"].get<double>(), jd["records_by_type"]["KNOTS"].get<double>());
  EXPECT_LE(st["max_error_mm"].get<double>(), 3.0);
  EXPECT_GT(st["max_error_mm"].get<double>(), 0.0);
  // STATS compression_ratio is the payload ratio, over the same frames and payload as the file's.
  EXPECT_DOUBLE_EQ(st["compression_ratio"].get<double>(), j["ratio"]["payload"].get<double>());
  // Text: one counter a line.
  const auto text = run_tool(dir, {"stats", d.endpoint}, 30s);
  ASSERT_EQ(text.exit_code, 0) << text.err;
  EXPECT_EQ(number_after(text.out, "frames_in"), frames) << text.out;
}

TEST(Live, ACutShortRecordingReplaysItsCompletePrefixWithAWarning) {
  KNOTSTREAM_REQUIRE_CORPUS();
  knotstream::test::watchdog w(120s, "Live.ACutShortRecordingReplays...");
  temp_dir dir("live-cut");
  // 541 frames at 240 Hz, compressed, then cut in the middle of a record as a daemon killed
  // while writing its spool leaves it.
  const auto source = corpus_file("Walking_Hybrid_2.c3d");
  const auto frames = parse_json(run_tool(dir, {"info", source.string(), "--json"}))["frames"].get<std::uint64_t>();
  const std::string whole = dir / "whole.ksr", cut = dir / "cut.ksr";
  ASSERT_EQ(run_tool(dir, {"compress", source.string(), "-o", whole, "--err", "3mm", "-q"}).exit_code, 0);
  // (4/5: a version 2 file keeps its whole 4 KiB blocks, and this one has four.)
  copy_prefix(whole, cut, fs::file_size(whole) * 4 / 5);
  const auto cut_info = parse_json(run_tool(dir, {"info", cut, "--json"}));
  ASSERT_EQ(cut_info["details"]["ending"], "truncated");
  const auto complete = cut_info["details"]["complete_bytes"].get<std::uint64_t>();

  auto d = live_daemon(dir, {"--replay", cut, "--paced", "true"});
  ASSERT_FALSE(d.endpoint.empty()) << read_text(dir / "knotstreamd.log");
  const std::string rec = dir / "session.ksr";
  const auto r = run_tool(dir, {"record", d.endpoint, "-o", rec, "-q"}, 60s);
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;

  // The warning says where the file was cut (where `info` says its complete part ends) and how
  // many frames it kept ...
  const std::string log = read_text(dir / "knotstreamd.log");
  const auto warning = log.find("cut short at byte " + std::to_string(complete) + ": ");
  ASSERT_NE(warning, std::string::npos) << log;
  const auto line = log.rfind('\n', warning) == std::string::npos ? 0 : log.rfind('\n', warning);
  EXPECT_NE(log.substr(line, warning - line).find("warn"), std::string::npos) << "not a warning: " << log;
  const auto kept_at = log.find(" frames recovered", warning);
  ASSERT_NE(kept_at, std::string::npos) << log;
  auto digits = kept_at;
  while (digits > 0 && std::isdigit(static_cast<unsigned char>(log[digits - 1]))) --digits;
  ASSERT_LT(digits, kept_at) << log;
  const auto kept = std::stoull(log.substr(digits, kept_at - digits));
  EXPECT_GT(kept, frames / 3);
  EXPECT_LT(kept, frames);
  // ... and the session the daemon served is those frames, ended cleanly.
  const auto info = parse_json(run_tool(dir, {"info", rec, "--json"}));
  EXPECT_EQ(info["frames"].get<std::uint64_t>(), kept);
  EXPECT_EQ(info["details"]["ending"], "clean");
  EXPECT_EQ(info["details"]["end_frames_in"].get<std::uint64_t>(), kept);
}

TEST(Live, TailShowsEveryMarkerAndStopsOnItsBound) {
  KNOTSTREAM_REQUIRE_CORPUS();
  knotstream::test::watchdog w(120s, "Live.TailShowsEveryMarker...");
  temp_dir dir("live-tail");
  // 340 frames at 200 Hz, 55 markers; looped, so a viewer can join at any time.
  const auto source = corpus_file("Qualisys.c3d");
  const auto labels = labels_of(parse_json(run_tool(dir, {"info", source.string(), "--json"})));
  auto d = live_daemon(dir, {"--replay", source.string(), "--paced", "true", "--loop", "true", "--sync-interval", "200ms"});
  ASSERT_FALSE(d.endpoint.empty()) << read_text(dir / "knotstreamd.log");

  // 12 updates, 2 a second: it ends by itself after about 6 s, exit 0.
  const auto t = run_tool(dir, {"tail", d.endpoint, "--plain", "--updates", "12"}, 60s);
  ASSERT_EQ(t.exit_code, 0) << t.out << t.err;
  EXPECT_EQ(t.out.find("\033["), std::string::npos) << "--plain writes no control codes";
  // Each update is a header line; each lists every marker.
  std::size_t updates = 0;
  for (std::size_t p = t.out.find(d.endpoint + "  frame"); p != std::string::npos;
       p = t.out.find(d.endpoint + "  frame", p + 1)) {
    ++updates;
  }
  EXPECT_EQ(updates, 12u) << t.out;
  const auto last_update = t.out.substr(t.out.rfind(d.endpoint + "  frame"));
  for (const auto& l : labels) EXPECT_NE(last_update.find("  " + l + " "), std::string::npos) << l;
  // By the last update the viewer has joined at a SYNC and decoded positions of every marker the
  // source shows (Qualisys.c3d has no gaps).
  std::size_t positions = 0;
  for (std::size_t p = last_update.find(" mm  (frame "); p != std::string::npos;
       p = last_update.find(" mm  (frame ", p + 1)) {
    ++positions;
  }
  EXPECT_EQ(positions, labels.size()) << last_update;
  EXPECT_NE(last_update.find("knots/s"), std::string::npos);

  // --duration bounds it by time instead.
  const auto t0 = std::chrono::steady_clock::now();
  const auto t2 = run_tool(dir, {"tail", d.endpoint, "--plain", "--duration", "1"}, 60s);
  EXPECT_EQ(t2.exit_code, 0) << t2.err;
  EXPECT_GE(std::chrono::steady_clock::now() - t0, 1s);

  // stats on a live session: the counters grow.
  auto a = parse_json(run_tool(dir, {"stats", d.endpoint, "--json"}, 30s));
  json b;
  EXPECT_TRUE(wait_until(
      [&] {
        b = parse_json(run_tool(dir, {"stats", d.endpoint, "--json"}, 30s));
        return b.value("frames_in", 0.0) > a.value("frames_in", 0.0);
      },
      20s, "a later stats to count more frames", 200ms));
  EXPECT_GT(a["frames_in"].get<double>(), 0.0);
  EXPECT_GE(b["knots_out"].get<double>(), a["knots_out"].get<double>());
  EXPECT_GT(b["knots_out"].get<double>(), 0.0);
}

TEST(Live, ABadEndpointOrAnAbsentServerIsAClearErrorNotAHang) {
  knotstream::test::watchdog w(60s, "Live.ABadEndpoint...");
  temp_dir dir("bad-endpoint");
  const auto bad = run_tool(dir, {"stats", "localhost"});
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_NE(bad.err.find("is not HOST:PORT"), std::string::npos) << bad.err;
  const auto port = run_tool(dir, {"tail", "127.0.0.1:99999"});
  EXPECT_EQ(port.exit_code, 2);
  EXPECT_NE(port.err.find("the port must be 1-65535"), std::string::npos) << port.err;
  // Nothing listens there (a port that was free a moment ago): stats gives up with the reason.
  const auto ep = "127.0.0.1:" + std::to_string(knotstream::test::free_tcp_port());
  const auto none = run_tool(dir, {"stats", ep, "--timeout", "2"}, 30s);
  EXPECT_EQ(none.exit_code, 6);  // exit_code::peer_failure
  EXPECT_NE(none.err.find(ep), std::string::npos) << none.err;
  EXPECT_NE(none.err.find("connect"), std::string::npos) << none.err;
}

}  // namespace
