// Source strings: every form parsed, every mistake named.
#include <gtest/gtest.h>

#include "knotstream/drivers/source_spec.hpp"
#include "test_sink.hpp"

namespace kd = knotstream::drivers;

TEST(SourceSpec, ParsesSerial) {
  auto s = kd::parse_source_spec("serial:/dev/ttyUSB0?baud=3000000&rate=500");
  ASSERT_TRUE(s.ok()) << s.err().message;
  EXPECT_EQ(s->type, kd::source_spec::kind::serial);
  EXPECT_EQ(s->serial.path, "/dev/ttyUSB0");
  EXPECT_EQ(s->serial.baud, 3'000'000u);
  EXPECT_EQ(s->device.rate_hz, 500);
  auto d = kd::parse_source_spec("serial:/dev/serial/by-id/usb-FTDI_x-if00");
  ASSERT_TRUE(d.ok());
  EXPECT_EQ(d->serial.baud, 921'600u);
  EXPECT_EQ(d->device.rate_hz, 0);
}

TEST(SourceSpec, ParsesUsb) {
  auto s = kd::parse_source_spec("usb:1D50:6188/SN-42?rate=1000&transfers=8&transfer_size=65536");
  ASSERT_TRUE(s.ok()) << s.err().message;
  EXPECT_EQ(s->type, kd::source_spec::kind::usb);
  EXPECT_EQ(s->usb.vendor_id, 0x1d50);
  EXPECT_EQ(s->usb.product_id, 0x6188);
  EXPECT_EQ(s->usb.serial, "SN-42");
  EXPECT_EQ(s->usb.transfers_in_flight, 8);
  EXPECT_EQ(s->usb.transfer_size, 65536);
  EXPECT_EQ(s->device.rate_hz, 1000);
  EXPECT_EQ(kd::describe_match(s->usb), "1d50:6188 serial SN-42");
  EXPECT_TRUE(s->usb.hotplug);  // reconnect on hotplug arrivals unless told otherwise
  auto polling = kd::parse_source_spec("usb:1d50:6188?hotplug=0");
  ASSERT_TRUE(polling.ok()) << polling.err().message;
  EXPECT_FALSE(polling->usb.hotplug);
  auto bad = kd::parse_source_spec("usb:1d50:6188?hotplug=2");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.err().message.find("hotplug=2 is outside 0-1"), std::string::npos) << bad.err().message;
}

TEST(SourceSpec, ParsesReplayAndBuildsIt) {
  const std::string path = knotstream::test::bundled_recording().string();
  auto s = kd::parse_source_spec("replay:" + path + "?rate=1000&loop=1&paced=0");
  ASSERT_TRUE(s.ok()) << s.err().message;
  EXPECT_EQ(s->recording, path);
  EXPECT_EQ(s->replay.rate_hz, 1000);
  EXPECT_TRUE(s->replay.loop);
  EXPECT_FALSE(s->replay.paced);
  auto src = kd::make_source(*s);
  knotstream::test::recording_sink sink;
  src->start(sink);
  ASSERT_TRUE(sink.wait_for([&] { return sink.frames.size() >= 3000; }));  // resampled and looping
  src->stop();
  EXPECT_NE(src->describe().find("1000"), std::string::npos) << src->describe();
  EXPECT_EQ(sink.frames[2999].counter, 2999u);
}

TEST(SourceSpec, NamesEveryMistake) {
  struct bad_case {
    const char* text;
    const char* says;
  };
  for (const bad_case& c : {bad_case{"ttyUSB0", "expected serial:"}, bad_case{"tcp:host", "unknown source kind \"tcp\""},
                            bad_case{"serial:", "without a tty path"}, bad_case{"serial:/dev/x?baud=fast", "not a number"},
                            bad_case{"serial:/dev/x?rate=2000", "rate=2000 is outside 60-1000"},
                            bad_case{"serial:/dev/x?speed=1", "unknown source option \"speed\""},
                            bad_case{"serial:/dev/x?baud", "not key=value"}, bad_case{"usb:1d50", "needs VID:PID"},
                            bad_case{"usb:1d50:zz", "product id=zz is not a number"},
                            bad_case{"usb:11d50:6188", "not two 16-bit hex numbers"},
                            bad_case{"replay:", "without a file"}, bad_case{"replay:x.c3d?loop=2", "loop=2 is outside 0-1"}}) {
    auto r = kd::parse_source_spec(c.text);
    ASSERT_FALSE(r.ok()) << c.text;
    EXPECT_NE(r.err().message.find(c.says), std::string::npos) << c.text << ": " << r.err().message;
  }
  auto missing = kd::parse_source_spec("replay:/nonexistent.c3d");
  ASSERT_TRUE(missing.ok());
  EXPECT_THROW(kd::make_source(*missing), std::runtime_error);
}
