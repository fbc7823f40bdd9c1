// issue #18 item 15: a recording that spans two sessions, as a recorder writes it when its daemon
// is killed and restarted under it: the first session without END, then a second one, both
// numbering their frames from the same first frame. Made in the test from the bundled recording by the daemon's
// session pipeline (compress_to_recording), the first session cut after half its records, and
// written by the recording writer. Through the library: the frames no session made final are
// counted and never emitted, the others equal the uncut session's bit for bit, and the replay
// refuses the file naming the sessions. Through the tool: `info` lists the sessions and how each
// ended, with a warning; `decode` refuses without --session, and writes one or each.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <filesystem>
#include <fstream>
#include <string>
#include <variant>
#include <vector>

#include "knotstream/drivers/replay_file.hpp"
#include "knotstream/formats/csv.hpp"
#include "knotstream/formats/load.hpp"
#include "knotstream/protocol/recording.hpp"
#include "knotstream/session/compress_to_recording.hpp"
#include "knotstream/session/sample_decoder.hpp"
#include "knotstream/test/corpus.hpp"
#include "tool_runner.hpp"

namespace {

namespace proto = knotstream::protocol;
namespace ks = knotstream::session;
using json = nlohmann::json;
using knotstream::test::read_text;
using knotstream::test::temp_dir;
using knotstream::test::tools::parse_json;
using knotstream::test::tools::run_tool;

const std::string k_tool = KNOTSTREAM_TOOL_PATH;

// The records of one session of `t` as knotstreamd makes them (session id all `id`).
std::vector<proto::record> session_records(const knotstream::trajectory& t, std::uint8_t id) {
  ks::pipeline_config pc;
  pc.error_bound_mm = 1.0;
  pc.session.fill(id);
  ks::source_identity who;
  who.labels = t.labels;
  who.rate_hz = t.rate_hz;
  who.device_model = "replay";
  who.device_serial = "test";
  auto file = ks::compress_to_recording(t, pc, who, {.version = 1});
  EXPECT_TRUE(file.ok()) << file.err().describe();
  auto c = proto::read_recording(file->bytes);
  EXPECT_FALSE(c.failure.has_value());
  return c.records;
}

std::vector<std::uint8_t> write_file(const std::vector<proto::record>& records) {
  proto::recording_writer w;
  std::vector<std::uint8_t> bytes;
  w.begin(bytes);
  for (const auto& r : records) EXPECT_TRUE(w.append(r.body, bytes, r.flags).ok()) << proto::to_string(proto::type_of(r.body));
  EXPECT_TRUE(w.finish(bytes).ok());
  return bytes;
}

std::vector<ks::decoded_frame> decode(const std::vector<proto::record>& records, ks::sample_decoder& d) {
  std::vector<ks::decoded_frame> frames;
  for (const auto& r : records) EXPECT_TRUE(d.on_record(r, frames).ok());
  d.finish(frames);
  return frames;
}

struct two_sessions {
  std::vector<proto::record> first_whole, first_cut, second, file_records;
  std::vector<std::uint8_t> file;
  std::uint64_t first_frame = 0;      // both sessions' (the recording's first frame number)
  std::uint64_t first_final_end = 0;  // frame_end of the cut session's last KNOTS
  std::uint64_t first_frames = 0;     // the cut session's final frames
  std::size_t second_frames = 0;
};

two_sessions make_two_sessions() {
  auto t = knotstream::formats::load_recording(knotstream::test::bundled_recording());
  EXPECT_TRUE(t.ok());
  two_sessions s;
  s.first_whole = session_records(*t, 0x11);
  s.second = session_records(*t, 0x22);
  s.second_frames = t->frames;
  // The daemon dies after half the session's records: no END, its last KNOTS at the cut.
  for (std::size_t i = 0; i < s.first_whole.size() / 2; ++i) {
    s.first_cut.push_back(s.first_whole[i]);
    if (const auto* k = std::get_if<proto::knots>(&s.first_whole[i].body)) s.first_final_end = k->frame_end;
  }
  s.first_frame = std::get<proto::descriptor>(s.first_whole.front().body).first_frame;
  s.first_frames = s.first_final_end - s.first_frame;
  s.file_records = s.first_cut;
  s.file_records.insert(s.file_records.end(), s.second.begin(), s.second.end());
  s.file = write_file(s.file_records);
  return s;
}

TEST(MultiSession, FramesNoSessionMadeFinalAreCountedNeverEmittedAndTheReplayRefusesTheFile) {
  const auto s = make_two_sessions();
  ks::sample_decoder both;
  const auto frames = decode(s.file_records, both);
  ks::sample_decoder whole;
  const auto reference = decode(s.first_whole, whole);
  ASSERT_EQ(whole.stats().frames_not_final, 0u);
  // Session 1: exactly its final frames, the same as the uncut session's; then session 2 whole.
  ASSERT_EQ(frames.size(), s.first_frames + s.second_frames);
  for (std::size_t i = 0; i < s.first_frames; ++i) {
    ASSERT_EQ(frames[i].frame, s.first_frame + i);
    ASSERT_EQ(frames[i].valid, reference[i].valid) << "frame " << i;
    for (std::size_t c = 0; c < frames[i].valid.size(); ++c) {
      if (!frames[i].valid[c]) continue;
      const auto &a = frames[i].positions_mm[c], &b = reference[i].positions_mm[c];
      ASSERT_TRUE(a.x == b.x && a.y == b.y && a.z == b.z) << "frame " << i << " channel " << c;
    }
  }
  for (std::size_t i = 0; i < s.second_frames; ++i) ASSERT_EQ(frames[s.first_frames + i].frame, s.first_frame + i);
  EXPECT_GT(both.stats().frames_not_final, 0u) << "the cut session decoded past its last final frame";
  std::printf("session 1 cut at frame %llu: %llu decoded frames never final, not emitted\n",
              static_cast<unsigned long long>(s.first_final_end),
              static_cast<unsigned long long>(both.stats().frames_not_final));

  // A session that ends without END at the end of the records: the same at finish().
  ks::sample_decoder cut;
  const auto alone = decode(s.first_cut, cut);
  EXPECT_EQ(alone.size(), s.first_frames);
  EXPECT_EQ(cut.stats().frames_not_final, both.stats().frames_not_final);

  // The replay plays one session: a file of two is refused, not merged.
  const auto replay = knotstream::drivers::decode_knotstream_recording(s.file);
  ASSERT_FALSE(replay.ok());
  EXPECT_NE(replay.err().message.find("more than one session"), std::string::npos) << replay.err().describe();
}

TEST(MultiSession, InfoListsTheSessionsAndDecodeWritesEachOrRefusesNamingThem) {
  const auto s = make_two_sessions();
  ks::sample_decoder both;
  (void)decode(s.file_records, both);
  temp_dir dir("multi-session");
  const std::string file = dir / "restarted.ksr";
  {
    std::ofstream os(file, std::ios::binary);
    os.write(reinterpret_cast<const char*>(s.file.data()), std::streamsize(s.file.size()));
  }
  const std::string cut_text = "cut: the daemon's session ended without END";

  const auto info = run_tool(k_tool, dir, {"info", file, "--json"});
  EXPECT_EQ(info.exit_code, 0) << info.out << info.err;
  const auto j = parse_json(info);
  EXPECT_EQ(j["details"]["sessions"], 2);
  ASSERT_EQ(j["session_list"].size(), 2u) << j.dump(1);
  EXPECT_EQ(j["session_list"][0]["id"], std::string(32, '1'));
  EXPECT_EQ(j["session_list"][0]["ended"], cut_text);
  EXPECT_EQ(j["session_list"][0]["frames"], s.first_frames);
  EXPECT_EQ(j["session_list"][0]["frames_not_final"], both.stats().frames_not_final);
  EXPECT_EQ(j["session_list"][1]["id"], std::string(32, '2'));
  EXPECT_EQ(j["session_list"][1]["ended"], "END (source ended)");
  EXPECT_EQ(j["session_list"][1]["frames"], s.second_frames);
  EXPECT_EQ(j["details"]["frames_complete"], s.first_frames + s.second_frames);
  ASSERT_FALSE(j["warnings"].empty());
  EXPECT_NE(j["warnings"][0].get<std::string>().find("the file spans 2 sessions"), std::string::npos) << j["warnings"];
  const auto text = run_tool(k_tool, dir, {"info", file});
  EXPECT_NE(text.out.find("1: id " + std::string(32, '1')), std::string::npos) << text.out;
  EXPECT_NE(text.out.find(cut_text), std::string::npos) << text.out;

  // Without --session: refused (exit 2, usage), naming both sessions; nothing written.
  const std::string csv = dir / "out.csv";
  const auto refused = run_tool(k_tool, dir, {"decode", file, "-o", csv});
  EXPECT_EQ(refused.exit_code, 2) << refused.out << refused.err;
  EXPECT_NE(refused.err.find("spans 2 sessions"), std::string::npos) << refused.err;
  EXPECT_NE(refused.err.find("session 1: " + std::to_string(s.first_frames) + " frames, " + cut_text),
            std::string::npos)
      << refused.err;
  EXPECT_NE(refused.err.find("session 2: " + std::to_string(s.second_frames) + " frames, END"), std::string::npos)
      << refused.err;
  EXPECT_FALSE(std::filesystem::exists(csv));

  // --session all: one file each; the frames never final are said, not written.
  const auto all = run_tool(k_tool, dir, {"decode", file, "-o", csv, "--session", "all"});
  ASSERT_EQ(all.exit_code, 0) << all.out << all.err;
  EXPECT_NE(all.out.find(std::to_string(both.stats().frames_not_final) +
                         " frames of session 1 were never final (" + cut_text + "): not decoded"),
            std::string::npos)
      << all.out;
  const auto rows = [](const std::string& path) {
    auto t = knotstream::formats::read_csv(read_text(path));
    EXPECT_TRUE(t.ok()) << path;
    return t.ok() ? t->frames : 0;
  };
  EXPECT_EQ(rows(dir / "out-1.csv"), s.first_frames);
  EXPECT_EQ(rows(dir / "out-2.csv"), s.second_frames);

  // --session K: that one; a K the file does not hold is refused.
  const auto second = run_tool(k_tool, dir, {"decode", file, "-o", dir / "second.csv", "--session", "2"});
  ASSERT_EQ(second.exit_code, 0) << second.out << second.err;
  EXPECT_EQ(rows(dir / "second.csv"), s.second_frames);
  EXPECT_EQ(read_text(dir / "second.csv"), read_text(dir / "out-2.csv"));
  const auto third = run_tool(k_tool, dir, {"decode", file, "-o", dir / "third.csv", "--session", "3"});
  EXPECT_EQ(third.exit_code, 2) << third.out << third.err;
  EXPECT_NE(third.err.find("holds 2 sessions"), std::string::npos) << third.err;
}

}  // namespace
