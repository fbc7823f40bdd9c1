#include "knotstream/daemon/config.hpp"

#include <gtest/gtest.h>

#include <fstream>
#include <set>
#include <sstream>
#include <vector>

#include "knotstream/test/files.hpp"

namespace knotstream::daemon {
namespace {

using test::read_text;

TEST(Config, DefaultsAreLoopbackReplayWithHundredMillisecondLatency) {
  auto c = parse_config("", "empty.toml");
  ASSERT_TRUE(c.ok()) << c.err().describe();
  EXPECT_EQ(c->listen.address, "127.0.0.1");
  EXPECT_EQ(c->source.kind, source_kind::replay);
  EXPECT_EQ(c->codec.max_latency, std::chrono::milliseconds(100));
  EXPECT_EQ(c->codec.batch_interval, std::chrono::milliseconds(0));  // auto
  EXPECT_DOUBLE_EQ(c->codec.error_bound_mm, 5.0);
  // A replay source with no recording is not a runnable configuration.
  auto v = validate(*c);
  ASSERT_FALSE(v.ok());
  EXPECT_NE(v.err().message.find("source.path"), std::string::npos);
}

TEST(Config, ExampleFileShippedInSystemdParsesAndValidates) {
  const std::string text = read_text(KNOTSTREAM_EXAMPLE_CONFIG);
  ASSERT_FALSE(text.empty());
  auto c = parse_config(text, "knotstreamd.toml");
  ASSERT_TRUE(c.ok()) << c.err().describe();
  EXPECT_EQ(c->source.kind, source_kind::serial);
  EXPECT_EQ(c->source.serial_device, "/dev/ttyUSB0");
  EXPECT_EQ(c->source.serial_baud, 3'000'000u);
  EXPECT_EQ(c->delivery.retention_max_bytes, 64ull << 20);
  EXPECT_EQ(c->spool.directory, "/var/lib/knotstreamd");
  EXPECT_EQ(c->spool.rotate_interval, std::chrono::seconds(3600));
  EXPECT_TRUE(validate(*c).ok());
}

TEST(Config, ValuesWithUnitsAreConverted) {
  auto c = parse_config(R"(
[source]
kind = "usb"
usb_id = "04b4:00F1"
[codec]
error_bound = "0.5cm"
error_bound_angle = "0.002rad"
error_bound_moment = "0.01Nm"
max_latency = "20ms"
batch_interval = "5ms"
[delivery]
client_queue_bytes = "512KiB"
)", "t.toml");
  ASSERT_TRUE(c.ok()) << c.err().describe();
  EXPECT_EQ(c->source.usb_vid, 0x04b4);
  EXPECT_EQ(c->source.usb_pid, 0x00f1);
  EXPECT_DOUBLE_EQ(c->codec.error_bound_mm, 5.0);
  EXPECT_EQ(c->codec.max_latency, std::chrono::milliseconds(20));
  EXPECT_EQ(c->codec.batch_interval, std::chrono::milliseconds(5));
  auto a = parse_config("[codec]\nbatch_interval = \"auto\"", "t.toml");
  ASSERT_TRUE(a.ok()) << a.err().describe();
  EXPECT_EQ(a->codec.batch_interval, std::chrono::milliseconds(0));
  EXPECT_EQ(c->delivery.client_queue_bytes, 512u * 1024u);
  // What the session pipeline is given: the interval as set; auto bounds the batch's samples.
  const auto pc = pipeline_config_for(c->codec);
  EXPECT_DOUBLE_EQ(pc.error_bound_mm, 5.0);
  EXPECT_EQ(pc.max_latency, std::chrono::microseconds(20'000));
  EXPECT_EQ(pc.batch_interval, std::chrono::microseconds(5'000));
  EXPECT_EQ(pc.batch_max_samples, 0u);
  // Model outputs' bounds keep the unit they were given in (converted per channel).
  EXPECT_EQ(pc.model_bounds.angle, (quantity{0.002, "rad"}));
  EXPECT_EQ(pc.model_bounds.moment, (quantity{0.01, "Nm"}));
  EXPECT_EQ(pc.model_bounds.force, (quantity{0.01, "N"}));
  const auto pa = pipeline_config_for(a->codec);
  EXPECT_EQ(pa.batch_interval, std::chrono::microseconds(0));
  EXPECT_EQ(pa.batch_max_samples, k_auto_batch_samples);
}

struct bad_case {
  const char* toml;
  const char* must_mention;
};

class ConfigErrors : public testing::TestWithParam<bad_case> {};

TEST_P(ConfigErrors, NameTheOffendingKey) {
  auto c = parse_config(GetParam().toml, "bad.toml");
  ASSERT_FALSE(c.ok());
  EXPECT_NE(c.err().message.find(GetParam().must_mention), std::string::npos) << c.err().message;
  EXPECT_NE(c.err().message.find("bad.toml"), std::string::npos) << c.err().message;
}

INSTANTIATE_TEST_SUITE_P(
    Config, ConfigErrors,
    testing::Values(bad_case{"[codec]\nerror_bound = \"-1mm\"", "codec.error_bound"},
                    bad_case{"[codec]\nerror_bound = 5", "codec.error_bound"},
                    bad_case{"[codec]\nmax_latency = \"100\"", "codec.max_latency"},
                    bad_case{"[codec]\nerror_bound_angle = \"0.1\"", "codec.error_bound_angle: angle bound '0.1' needs a unit"},
                    bad_case{"[codec]\nerror_bound_force = \"1mm\"", "codec.error_bound_force: unknown force unit"},
                    bad_case{"[codec]\nbatch_interval = \"often\"", "codec.batch_interval"},
                    bad_case{"[codec]\nbatch_interval = \"0ms\"", "codec.batch_interval"},
                    bad_case{"[listen]\nport = 70000", "listen.port"},
                    bad_case{"[listen]\nprot = 7455", "listen.prot: unknown setting"},
                    bad_case{"[source]\nkind = \"firewire\"", "source.kind"},
                    bad_case{"[source]\nusb_id = \"zz:11\"", "source.usb_id"},
                    bad_case{"[delivery]\nclient_queue_bytes = \"1 TB\"", "delivery.client_queue_bytes"},
                    bad_case{"[log]\nlevel = \"loud\"", "log.level"},
                    bad_case{"[codec\nerror_bound = 1", "bad.toml:1"},
                    bad_case{"[a.b]\nc = 1", "a.b"}));

// One list of keys: each has its own flag and help, and the shipped example file documents it
// (set or commented out, under its section).
TEST(Config, EveryKeyHasAFlagAndIsDocumentedInTheExampleFile) {
  const std::string text = read_text(KNOTSTREAM_EXAMPLE_CONFIG);
  std::set<std::string> documented;
  std::istringstream lines(text);
  std::string line, section;
  while (std::getline(lines, line)) {
    if (line.rfind("[", 0) == 0) {
      section = line.substr(1, line.find(']') - 1);
      continue;
    }
    std::string_view l = line;
    if (l.rfind("# ", 0) == 0) l.remove_prefix(2);
    const auto eq = l.find(" = ");
    if (eq == std::string_view::npos || l.substr(0, eq).find(' ') != std::string_view::npos) continue;
    documented.insert(section + "." + std::string(l.substr(0, eq)));
  }
  std::set<std::string_view> flags, keys;
  ASSERT_GE(config_keys().size(), 31u);
  for (const auto& k : config_keys()) {
    EXPECT_TRUE(keys.insert(k.key).second) << k.key;
    EXPECT_EQ(k.flag.rfind("--", 0), 0u) << k.key;
    EXPECT_TRUE(flags.insert(k.flag).second) << k.flag << " is the flag of two keys";
    EXPECT_FALSE(k.help.empty()) << k.key;
    EXPECT_TRUE(documented.count(std::string(k.key))) << k.key << " is not in systemd/knotstreamd.toml";
    // The reader accepts every listed key (and only those: see ConfigErrors).
    const auto dot = k.key.find('.');
    const std::string probe = "[" + std::string(k.key.substr(0, dot)) + "]\n" + std::string(k.key.substr(dot + 1)) + " = []\n";
    auto c = parse_config(probe, "probe.toml");
    ASSERT_FALSE(c.ok()) << k.key;
    EXPECT_EQ(c.err().message.find("unknown setting"), std::string::npos) << c.err().message;
  }
  for (const char* k : {"delivery.handshake_timeout", "delivery.retention_max_bytes"}) EXPECT_TRUE(keys.count(k)) << k;
  EXPECT_EQ(documented.size(), keys.size()) << "systemd/knotstreamd.toml documents a key the daemon does not know";
}

TEST(Config, OverridesGoThroughTheParserAndNameTheKey) {
  auto base = parse_config("[source]\nkind = \"serial\"\ndevice = \"/dev/ttyUSB0\"", "f.toml");
  ASSERT_TRUE(base.ok());
  const std::vector<key_override> o{{"delivery.handshake_timeout", "2s"},
                                    {"delivery.retention_max_bytes", "8MiB"},
                                    {"listen.port", "0"},
                                    {"source.paced", "false"},
                                    {"source.rate_hz", "240"},
                                    {"spool.directory", "/tmp/with \"quotes\" and \\"}};
  auto c = apply_overrides(*base, o);
  ASSERT_TRUE(c.ok()) << c.err().describe();
  EXPECT_EQ(c->delivery.handshake_timeout, std::chrono::seconds(2));
  EXPECT_EQ(c->delivery.retention_max_bytes, 8ull << 20);
  EXPECT_EQ(c->listen.port, 0);
  EXPECT_FALSE(c->source.replay_paced);
  EXPECT_DOUBLE_EQ(c->source.replay_rate_hz, 240);
  EXPECT_EQ(c->spool.directory, "/tmp/with \"quotes\" and \\");
  EXPECT_EQ(c->source.kind, source_kind::serial);  // from the file: no flag implied another
  EXPECT_EQ(c->source.serial_device, "/dev/ttyUSB0");

  // A replay path implies a replay source, unless the kind is given too.
  auto r = apply_overrides(*base, std::vector<key_override>{{"source.path", "walk.c3d"}});
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->source.kind, source_kind::replay);
  auto u = apply_overrides(*base, std::vector<key_override>{{"source.usb_id", "1d50:6188"}, {"source.kind", "serial"}});
  ASSERT_TRUE(u.ok());
  EXPECT_EQ(u->source.kind, source_kind::serial);

  auto bad = apply_overrides(*base, std::vector<key_override>{{"codec.error_bound", "5parsecs"}});
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.err().message.find("command line: codec.error_bound"), std::string::npos) << bad.err().message;
  auto port = apply_overrides(*base, std::vector<key_override>{{"listen.port", "70000"}});
  ASSERT_FALSE(port.ok());
  EXPECT_NE(port.err().message.find("listen.port: must be between 0 and 65535"), std::string::npos) << port.err().message;
  auto unknown = apply_overrides(*base, std::vector<key_override>{{"listen.prot", "1"}});
  ASSERT_FALSE(unknown.ok());
  EXPECT_NE(unknown.err().message.find("listen.prot: unknown setting"), std::string::npos);
}

TEST(Config, CrossFieldRules) {
  auto c = parse_config("[source]\nkind = \"serial\"", "t.toml");
  ASSERT_TRUE(c.ok());
  auto v = validate(*c);
  ASSERT_FALSE(v.ok());
  EXPECT_NE(v.err().message.find("source.device"), std::string::npos);

  auto d = parse_config("[source]\npath = \"x.c3d\"\n[codec]\nmax_latency = \"2s\"\nsync_interval = \"1s\"", "t.toml");
  ASSERT_TRUE(d.ok());
  EXPECT_FALSE(validate(*d).ok());
}

}  // namespace
}  // namespace knotstream::daemon
