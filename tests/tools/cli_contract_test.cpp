// What every program promises on its command line, checked as processes on real files: a length
// without its unit is refused everywhere, naming the units; one table of exit statuses (the one
// in docs/operations.md) for a missing file, a bad option and damaged input in every command; a
// decoded C3D numbers its frames as C3D does; the reader's warnings are never swallowed; and
// `knotstreamd --version` prints the version `knotstream --version` prints.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <optional>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "knotstream/core/exit_code.hpp"
#include "knotstream/formats/c3d.hpp"
#include "knotstream/test/process.hpp"
#include "knotstream/test/trial_check.hpp"
#include "test_files.hpp"

namespace {

namespace fs = std::filesystem;
using namespace std::chrono_literals;
using knotstream::exit_code;
using knotstream::to_int;
using knotstream::test::child_process;
using knotstream::test::read_text;
using knotstream::test::temp_dir;

const std::string k_tool = KNOTSTREAM_TOOL_PATH;
const std::string k_daemon = KNOTSTREAMD_PATH;
const fs::path k_source_dir = KNOTSTREAM_SOURCE_DIR;
const fs::path k_bundled = k_source_dir / "sim/data/Capture0002.c3d";
// A recording the daemon made (replay of the bundled file, 4 markers): its frames start at 0.
const fs::path k_daemon_recording = k_source_dir / "fuzz/drivers/corpus_ksr/bundled_4markers_gap.ksr";

using knotstream::test::run_result;

run_result run(const temp_dir& dir, const std::string& exe, std::vector<std::string> args) {
  return knotstream::test::run_to_exit(exe, dir, std::move(args));
}

run_result tool(const temp_dir& dir, std::vector<std::string> args) { return run(dir, k_tool, std::move(args)); }

void copy_prefix(const fs::path& from, const fs::path& to, std::uint64_t bytes) {
  fs::copy_file(from, to, fs::copy_options::overwrite_existing);
  fs::resize_file(to, bytes);
}

std::vector<std::uint8_t> bytes_of(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

// ---------------------------------------------------------------------------------------------
// Item 3: a bound without a unit.

TEST(Units, ABareNumberIsRefusedByEveryCommandAndTheDaemonNamingTheUnits) {
  temp_dir dir("cli-units");
  const std::string src = k_bundled.string(), out = dir / "out.ksr";
  // `--err 5` once meant 50 mm in `compress`, while the daemon refused it.
  const std::vector<std::vector<std::string>> cases = {
      {"compress", src, "-o", out, "--err", "5"},
      {"compress", src, "-o", out, "--max-latency", "100"},
      {"report", src, "--err", "0.5", "--no-sync"},
      {"report", src, "--err", "1mm,0.5", "--no-sync"},
      {"plot", src, "--marker", "r_asis", "--err", "5", "-o", dir / "f.svg"},
  };
  for (const auto& args : cases) {
    const auto r = tool(dir, args);
    EXPECT_EQ(r.exit_code, to_int(exit_code::usage)) << args[0] << " " << args[args.size() - 1] << ": " << r.err;
    EXPECT_NE(r.err.find("needs a unit"), std::string::npos) << r.err;
  }
  EXPECT_FALSE(fs::exists(out)) << "a refused bound must not write a file";
  EXPECT_FALSE(fs::exists(dir / "f.svg"));
  // The daemon's flag goes through the same parser and says the same.
  const auto d = run(dir, k_daemon, {"--check-config", "--error-bound", "5"});
  EXPECT_EQ(d.exit_code, to_int(exit_code::usage)) << d.err;
  EXPECT_NE(d.err.find("needs a unit: um, mm, cm or m"), std::string::npos) << d.err;
  const auto c = tool(dir, {"compress", src, "-o", out, "--err", "5"});
  EXPECT_NE(c.err.find("needs a unit: um, mm, cm or m"), std::string::npos) << c.err;

  // With a unit it is what it says: 5mm and 0.5cm are the same bound, stated as 5 mm.
  for (const char* bound : {"5mm", "0.5cm"}) {
    const auto ok = tool(dir, {"compress", src, "-o", out, "--err", bound});
    ASSERT_EQ(ok.exit_code, 0) << ok.err;
    EXPECT_NE(ok.out.find("ErrLim 5 mm"), std::string::npos) << ok.out;
  }
  // No help text still says a bare number is cm.
  for (const char* cmd : {"compress", "report", "plot"}) {
    const auto h = tool(dir, {cmd, "--help"});
    EXPECT_EQ(h.exit_code, 0);
    EXPECT_EQ(h.out.find("bare number"), std::string::npos) << h.out;
    EXPECT_EQ(h.out.find("cm unless"), std::string::npos) << h.out;
  }
}

// ---------------------------------------------------------------------------------------------
// Item 4: frame numbers of a decoded C3D.

TEST(Frames, ADecodedC3dStartsAtTheSourcesFirstFrameOrAtOne) {
  temp_dir dir("cli-frames");
  // A daemon recording numbers frames from 0 (the device counter); C3D numbers them from 1.
  const std::string c3d = dir / "live.c3d";
  ASSERT_EQ(tool(dir, {"decode", k_daemon_recording.string(), "-o", c3d, "-q"}).exit_code, 0);
  auto live = knotstream::formats::read_c3d(bytes_of(c3d));
  ASSERT_TRUE(live.ok()) << live.err().describe();
  EXPECT_EQ(live->points.first_frame, 1);
  EXPECT_EQ(live->info.header_first_frame, 1u);
  const auto info = tool(dir, {"info", c3d});
  EXPECT_EQ(info.exit_code, 0) << info.err;
  EXPECT_EQ(info.out.find("first frame number is 0"), std::string::npos) << info.out;
  // Every frame is still there, in order: the CSV decode (device numbering) has as many rows.
  const std::string csv = dir / "live.csv";
  ASSERT_EQ(tool(dir, {"decode", k_daemon_recording.string(), "-o", csv, "-q"}).exit_code, 0);
  std::size_t rows = 0;
  {
    std::ifstream in(csv);
    for (std::string line; std::getline(in, line);) rows += !line.empty();
  }
  EXPECT_EQ(rows, live->points.frames + 1);  // a header line, then one row a frame

  // A source that knows its first frame keeps it: the bundled file starts at 244.
  auto source = knotstream::formats::read_c3d(bytes_of(k_bundled));
  ASSERT_TRUE(source.ok());
  ASSERT_GT(source->points.first_frame, 1);
  for (const char* mode : {"stream", "offline"}) {
    const std::string ksr = dir / (std::string(mode) + ".ksr"), back = dir / (std::string(mode) + ".c3d");
    ASSERT_EQ(tool(dir, {"compress", k_bundled.string(), "-o", ksr, "--mode", mode, "-q"}).exit_code, 0);
    ASSERT_EQ(tool(dir, {"decode", ksr, "-o", back, "-q"}).exit_code, 0);
    auto decoded = knotstream::formats::read_c3d(bytes_of(back));
    ASSERT_TRUE(decoded.ok()) << decoded.err().describe();
    EXPECT_EQ(decoded->points.first_frame, source->points.first_frame) << mode;
    EXPECT_EQ(decoded->points.frames, source->points.frames) << mode;
  }
}

// ---------------------------------------------------------------------------------------------
// Item 9: exit statuses and messages.

TEST(ExitStatus, AMissingFileABadOptionAndDamagedInputAreOneStatusEach) {
  temp_dir dir("cli-exit");
  const std::string missing = dir / "no-such-file.c3d", missing_ksr = dir / "no-such-file.ksr";
  const std::string out = dir / "out.ksr";
  // A missing input: exit_code::no_input in every command (it was 105 in some, 1 in others).
  const std::vector<std::vector<std::string>> missing_cases = {
      {"compress", missing, "-o", out},
      {"decode", missing_ksr, "-o", dir / "x.c3d"},
      {"decode", k_daemon_recording.string(), "-o", dir / "x.c3d", "--reference", missing},
      {"convert", missing, dir / "x.trc"},
      {"info", missing},
      {"plot", missing, "--marker", "x", "-o", dir / "x.svg"},
      {"report", missing},
  };
  for (const auto& args : missing_cases) {
    const auto r = tool(dir, args);
    EXPECT_EQ(r.exit_code, to_int(exit_code::no_input)) << args[0] << ": " << r.err;
    EXPECT_NE(r.err.find("no-such-file"), std::string::npos) << r.err;
  }
  const auto cfg = run(dir, k_daemon, {"-c", missing});
  EXPECT_EQ(cfg.exit_code, to_int(exit_code::no_input)) << cfg.err;
  const auto replay = run(dir, k_daemon, {"--replay", missing, "--port", "0"});
  EXPECT_EQ(replay.exit_code, to_int(exit_code::no_input)) << replay.err;

  // A bad option or argument: exit_code::usage, from CLI11 and from the commands alike.
  const std::vector<std::vector<std::string>> usage_cases = {
      {"compress", "--no-such-option"},
      {"info"},
      {"decode", k_daemon_recording.string()},
      {"compress", k_bundled.string(), "-o", out, "--mode", "fast"},
      {"plot", k_bundled.string(), "--marker", "r_asis"},  // no -o: it used to write ./fig.svg
      {"decode", k_daemon_recording.string(), "-o", dir / "x.xyz"},
      {"no-such-command"},
  };
  for (const auto& args : usage_cases) {
    const auto r = tool(dir, args);
    EXPECT_EQ(r.exit_code, to_int(exit_code::usage)) << args[0] << ": " << r.err;
  }
  EXPECT_EQ(run(dir, k_daemon, {"--no-such-option"}).exit_code, to_int(exit_code::usage));
  EXPECT_EQ(tool(dir, {"--help"}).exit_code, 0);

  // Damaged input: exit_code::damaged_input, for a recording corrupt in the middle and a C3D
  // whose parameter section is cut.
  const std::string ksr = dir / "whole.ksr", bad = dir / "bad.ksr", c3d = dir / "cut.c3d";
  ASSERT_EQ(tool(dir, {"compress", k_bundled.string(), "-o", ksr, "-q"}).exit_code, 0);
  fs::copy_file(ksr, bad);
  {
    std::fstream f(bad, std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(static_cast<std::streamoff>(fs::file_size(bad) / 2));
    f.put('\x5a').put('\xa5');
  }
  copy_prefix(k_bundled, c3d, 1500);
  const std::vector<std::vector<std::string>> damaged_cases = {
      {"info", bad},
      {"decode", bad, "-o", dir / "x.csv"},
      {"convert", bad, dir / "y.ksr"},
      {"info", c3d},
      {"compress", c3d, "-o", out},
      {"convert", c3d, dir / "x.trc"},
  };
  for (const auto& args : damaged_cases) {
    const auto r = tool(dir, args);
    EXPECT_EQ(r.exit_code, to_int(exit_code::damaged_input)) << args[0] << " " << args[1] << ": " << r.err;
  }
}

TEST(ExitStatus, TheDocumentedTableIsTheOneInTheCode) {
  // docs/operations.md "Exit status": rows "| N | `name` | meaning |", in order.
  std::ifstream in(k_source_dir / "docs/operations.md");
  ASSERT_TRUE(in);
  std::string line;
  bool in_section = false;
  std::vector<std::pair<int, std::string>> rows;
  // A row: "| " digits " | `" name "` |" (std::regex trips GCC 12's maybe-uninitialized under ASan).
  const auto parse_row = [](const std::string& l) -> std::optional<std::pair<int, std::string>> {
    std::size_t i = 2, j = 2;
    if (l.rfind("| ", 0) != 0) return std::nullopt;
    while (j < l.size() && std::isdigit(static_cast<unsigned char>(l[j])) != 0) ++j;
    if (j == i || l.compare(j, 4, " | `") != 0) return std::nullopt;
    const std::size_t k = l.find("` |", j + 4);
    if (k == std::string::npos) return std::nullopt;
    return std::pair{std::stoi(l.substr(i, j - i)), l.substr(j + 4, k - j - 4)};
  };
  while (std::getline(in, line)) {
    if (line.rfind("## ", 0) == 0) in_section = line == "## Exit status";
    if (!in_section) continue;
    if (auto r = parse_row(line)) rows.push_back(*r);
  }
  ASSERT_EQ(rows.size(), knotstream::k_exit_codes.size());
  for (std::size_t i = 0; i < rows.size(); ++i) {
    EXPECT_EQ(rows[i].first, to_int(knotstream::k_exit_codes[i].code));
    EXPECT_EQ(rows[i].second, knotstream::k_exit_codes[i].name);
  }
  // And --help of both programs prints it.
  temp_dir dir("cli-help");
  for (const auto& exe : {k_tool, k_daemon}) {
    const auto h = run(dir, exe, {"--help"});
    EXPECT_NE(h.out.find(knotstream::exit_codes_help()), std::string::npos) << exe << ":\n" << h.out;
  }
}

TEST(Messages, ACutC3dWarnsInCompressAsInConvertAndInfo) {
  temp_dir dir("cli-cut");
  const std::string half = dir / "half.c3d";
  copy_prefix(k_bundled, half, fs::file_size(k_bundled) / 2);
  const auto c = tool(dir, {"compress", half, "-o", dir / "h.ksr", "-q"});
  const auto v = tool(dir, {"convert", half, dir / "h.trc"});
  ASSERT_EQ(v.exit_code, 0) << v.err;
  const auto warning = v.err.substr(0, v.err.find('\n'));
  ASSERT_NE(warning.find("knotstream: warning: "), std::string::npos) << v.err;
  EXPECT_NE(warning.find("complete frames"), std::string::npos) << warning;
  EXPECT_EQ(c.exit_code, 0) << c.err;
  EXPECT_NE(c.err.find(warning), std::string::npos) << "compress said:\n" << c.err;
  const auto i = tool(dir, {"info", half});
  EXPECT_NE(i.out.find(warning.substr(warning.find(half) + half.size() + 2)), std::string::npos) << i.out;
}

TEST(Messages, NoErrorStatesItsByteOffsetTwice) {
  // Cut the bundled C3D at every 61st byte of its parameter section and header: every message
  // names where the damage is, once ("... (dimensions at byte 1463) (at byte 1463)" before).
  temp_dir dir("cli-offsets");
  // "byte N) (at byte N)": the same offset stated twice.
  const auto twice = [](const std::string& text) {
    for (std::size_t p = text.find("byte "); p != std::string::npos; p = text.find("byte ", p + 1)) {
      std::size_t e = p + 5;
      while (e < text.size() && std::isdigit(static_cast<unsigned char>(text[e])) != 0) ++e;
      if (e == p + 5) continue;
      const std::string n = text.substr(p + 5, e - p - 5);
      if (text.compare(e, 11 + n.size() + 1, ") (at byte " + n + ")") == 0) return true;
    }
    return false;
  };
  const std::string cut = dir / "cut.c3d";
  std::size_t errors = 0;
  for (std::uint64_t n = 0; n < 12000; n += 61) {
    copy_prefix(k_bundled, cut, n);
    const auto r = tool(dir, {"info", cut});
    if (r.exit_code == 0) continue;
    ++errors;
    EXPECT_EQ(r.exit_code, to_int(exit_code::damaged_input)) << n << ": " << r.err;
    EXPECT_FALSE(twice(r.err)) << "cut at " << n << ": " << r.err;
  }
  EXPECT_GT(errors, 50u);
}

// ---------------------------------------------------------------------------------------------
// Item 10: plot and report.

TEST(Plot, AnUnknownMarkerListsTheLabelsAndTheReadmeExampleWorks) {
  temp_dir dir("cli-plot");
  const auto r = tool(dir, {"plot", k_bundled.string(), "--marker", "RASI", "-o", dir / "f.svg"});
  EXPECT_EQ(r.exit_code, to_int(exit_code::usage)) << r.err;
  for (const char* label : {"r_shoulder", "r_asis", "l_toe"}) EXPECT_NE(r.err.find(label), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir / "f.svg"));
  // The README's example, as printed there.
  std::ifstream readme(k_source_dir / "README.md");
  std::string line, example;
  while (std::getline(readme, line))
    if (line.find("knotstream plot ") != std::string::npos) example = line;
  ASSERT_FALSE(example.empty());
  std::istringstream words(example.substr(0, example.find('#')));
  std::vector<std::string> args;
  for (std::string w; words >> w;) args.push_back(w);
  ASSERT_GE(args.size(), 3u);
  args.erase(args.begin());  // "knotstream"
  args[1] = (k_source_dir / args[1]).string();
  for (std::size_t i = 0; i + 1 < args.size(); ++i)
    if (args[i] == "-o") args[i + 1] = dir / args[i + 1];
  const auto ok = tool(dir, args);
  EXPECT_EQ(ok.exit_code, 0) << example << "\n" << ok.err;
  EXPECT_TRUE(fs::exists(dir / "fig.svg")) << example;
  EXPECT_NE(ok.out.find("fig.svg"), std::string::npos) << "plot says where it wrote: " << ok.out;
}

std::size_t count_of(const std::string& text, const std::string& what) {
  std::size_t n = 0;
  for (auto at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) ++n;
  return n;
}

TEST(Plot, TheFigureHasTimeAndValueTicksAndShadesEveryGap) {
  temp_dir dir("cli-plot-axes");
  auto source = knotstream::formats::read_c3d(bytes_of(k_bundled));
  ASSERT_TRUE(source.ok());
  const auto& t = source->points;
  for (const char* label : {"r_ankle", "r_suppat", "l_heel"}) {
    const auto it = std::find(t.labels.begin(), t.labels.end(), label);
    ASSERT_NE(it, t.labels.end());
    const std::size_t m = std::size_t(it - t.labels.begin());
    std::size_t runs = 0;  // runs of frames where the marker is missing
    for (std::size_t f = 0; f < t.frames; ++f) {
      const bool missing = !t.is_valid(f, m) || !t.at(f, m).finite();
      const bool before = f > 0 && (!t.is_valid(f - 1, m) || !t.at(f - 1, m).finite());
      runs += missing && !before;
    }
    const std::string svg_path = dir / (std::string(label) + ".svg");
    const auto r = tool(dir, {"plot", k_bundled.string(), "--marker", label, "-o", svg_path});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const std::string svg = read_text(svg_path);
    EXPECT_EQ(count_of(svg, "class='gap'"), 3 * runs) << label;  // one shade a gap, in each panel
    // 2.75 s of recording: ticks at every 0.5 s, labelled, under each of the three panels.
    EXPECT_EQ(count_of(svg, "class='xtick'"), 3 * 6u) << label;
    EXPECT_NE(svg.find(">2.5</text>"), std::string::npos);
    EXPECT_GE(count_of(svg, "class='ytick'"), 3 * 3u) << label;
  }
}

TEST(Report, NoSyncPrintsNoSyncFigures) {
  temp_dir dir("cli-report");
  const auto r = tool(dir, {"report", k_bundled.string(), "--err", "5mm", "--no-sync"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.out.find("sync CR"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("offline CR"), std::string::npos) << r.out;
  EXPECT_NE(r.err.find("(1 of 1)"), std::string::npos) << "progress on stderr: " << r.err;
  const auto j = tool(dir, {"report", k_bundled.string(), "--err", "5mm", "--no-sync", "--json"});
  ASSERT_EQ(j.exit_code, 0) << j.err;
  const auto doc = nlohmann::json::parse(j.out);
  EXPECT_FALSE(doc["files"][0]["bounds"][0].contains("sync"));
  EXPECT_FALSE(doc["aggregate"][0].contains("sync_paper_cr"));
  EXPECT_TRUE(doc["aggregate"][0].contains("offline_paper_cr"));
}

// ---------------------------------------------------------------------------------------------
// Item 11: versions.

TEST(Version, TheDaemonPrintsTheToolsVersion) {
  temp_dir dir("cli-version");
  const auto t = tool(dir, {"--version"});
  const auto d = run(dir, k_daemon, {"--version"});
  ASSERT_EQ(t.exit_code, 0);
  ASSERT_EQ(d.exit_code, 0) << d.err;
  ASSERT_EQ(t.out.rfind("knotstream ", 0), 0u) << t.out;
  ASSERT_EQ(d.out.rfind("knotstreamd ", 0), 0u) << d.out;
  EXPECT_EQ(d.out.substr(std::string("knotstreamd ").size()), t.out.substr(std::string("knotstream ").size()));
}


// ---------------------------------------------------------------------------------------------
// Item 20: files of analog channels alone (the EMG files of c3d.org) compress, as sessions of zero
// channels, and decode back to a C3D with every analog number as it was.

TEST(AnalogOnly, EmgFilesCompressAndDecodeBackToTheSameAnalogData) {
  KNOTSTREAM_REQUIRE_C3D_ORG();
  temp_dir dir("cli-analog-only");
  for (const char* name : {"sample_00__Cometa_Systems__EMG_Data_Cometa.c3d", "sample_30__emgwl.c3d",
                           "sample_35__Mega_Electronics_Isokinetic_EMG_Angle_Torque_Sample_File.c3d"}) {
    SCOPED_TRACE(name);
    const fs::path source = knotstream::test::c3d_org_dir() / name;
    auto before = knotstream::formats::read_c3d(bytes_of(source));
    ASSERT_TRUE(before.ok()) << before.err().describe();
    ASSERT_EQ(before->points.marker_count(), 0u);
    ASSERT_GT(before->points.analog.channel_count(), 0u);
    const std::string ksr = dir / "emg.ksr", c3d = dir / "emg.c3d";
    const auto c = tool(dir, {"compress", source.string(), "-o", ksr, "--err", "1mm"});
    ASSERT_EQ(c.exit_code, 0) << c.out << c.err;
    EXPECT_NE(c.out.find("lossless (checked)"), std::string::npos) << c.out;
    const auto i = tool(dir, {"info", ksr});
    EXPECT_EQ(i.exit_code, 0) << i.out << i.err;
    EXPECT_NE(i.out.find("source ended"), std::string::npos) << i.out;
    const auto d = tool(dir, {"decode", ksr, "-o", c3d, "-q"});
    ASSERT_EQ(d.exit_code, 0) << d.out << d.err;
    auto after = knotstream::formats::read_c3d(bytes_of(c3d));
    ASSERT_TRUE(after.ok()) << after.err().describe();
    EXPECT_EQ(after->points.frames, before->points.frames);
    EXPECT_EQ(after->points.rate_hz, before->points.rate_hz);
    knotstream::test::expect_same_analog(before->points.analog, after->points.analog);
  }
  // The offline and sync payloads carry whole channels: analog alone is refused there, saying so,
  // before any file is written.
  const std::string offline = dir / "offline.ksr";
  const auto o = tool(dir, {"compress", (knotstream::test::c3d_org_dir() / "sample_30__emgwl.c3d").string(), "-o",
                            offline, "--err", "1mm", "--mode", "offline"});
  EXPECT_NE(o.exit_code, 0);
  EXPECT_NE(o.err.find("stream mode only"), std::string::npos) << o.err;
  EXPECT_FALSE(fs::exists(offline));
  // A file of neither markers nor analog channels is still refused, saying so.
  const auto e = tool(dir, {"compress", (knotstream::test::c3d_org_dir() / "examples__simple.c3d").string(), "-o",
                            std::string(dir / "simple.ksr"), "--err", "1mm"});
  EXPECT_NE(e.exit_code, 0);
  EXPECT_NE(e.err.find("no markers and no analog channels"), std::string::npos) << e.err;
}

}  // namespace
