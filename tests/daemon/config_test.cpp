#include "knotstream/daemon/config.hpp"

#include <gtest/gtest.h>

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
