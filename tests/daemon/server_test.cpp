// Integration tests of knotstreamd's server on 127.0.0.1 (port 0) with the replay source of the
// bundled recording. Each test is bounded in time: replays run as fast as the daemon takes them.
#include "knotstream/daemon/server.hpp"
#include "knotstream/daemon/sources.hpp"
#include "knotstream/drivers/replay_source.hpp"

#include <gtest/gtest.h>
#include <spdlog/sinks/base_sink.h>
#include <spdlog/spdlog.h>

#include <boost/asio/io_context.hpp>
#include <boost/asio/post.hpp>

#include <filesystem>
#include <future>
#include <sstream>
#include <thread>

#include "knotstream/formats/load.hpp"
#include "knotstream/protocol/recording.hpp"
#include "knotstream/test/corpus.hpp"
#include "knotstream/test/files.hpp"
#include "knotstream/test/session_check.hpp"
#include "knotstream/test/test_client.hpp"
#include "knotstream/test/wait.hpp"

namespace knotstream::daemon {
namespace {

using namespace std::chrono_literals;

config test_config() {
  config c;
  c.source.replay_path = test::bundled_recording();
  c.source.replay_paced = false;
  c.listen.port = 0;
  c.codec.error_bound_mm = 2.0;
  c.codec.sync_interval = 250ms;
  c.delivery.handshake_timeout = 1s;
  c.delivery.stall_timeout = 1s;
  return c;
}

// The daemon's log, kept in memory: written by the daemon's threads, read by the test's under
// the sink's own mutex (an ostream sink's stream would be read unlocked: a data race TSan sees).
class text_sink final : public spdlog::sinks::base_sink<std::mutex> {
 public:
  std::string text() {
    std::lock_guard<std::mutex> lock(mutex_);
    return text_;
  }

 protected:
  void sink_it_(const spdlog::details::log_msg& msg) override {
    spdlog::memory_buf_t formatted;
    formatter_->format(msg, formatted);
    text_.append(formatted.data(), formatted.size());
  }
  void flush_() override {}

 private:
  std::string text_;
};

// The daemon in-process: server + replay source, the io_context on its own thread. The
// destructor always stops the source, the loop and the thread.
struct daemon_fixture {
  config cfg;
  boost::asio::io_context io;
  std::shared_ptr<text_sink> log_text = std::make_shared<text_sink>();
  std::shared_ptr<spdlog::logger> log;
  std::unique_ptr<server> srv;
  std::unique_ptr<drivers::frame_source> source;
  std::thread loop;
  std::uint16_t port = 0;
  trajectory source_trajectory;

  explicit daemon_fixture(config c, std::vector<std::uint8_t> token = {}, bool start_source = true) : cfg(std::move(c)) {
    log = std::make_shared<spdlog::logger>("test", log_text);
    log->set_level(spdlog::level::debug);
    srv = std::make_unique<server>(io, cfg, std::move(token), log);
    srv->start();
    port = srv->port();
    source = make_source(cfg.source);
    srv->attach(*source);
    // What the replay plays (resampled when cfg.source.replay_rate_hz differs from the file's).
    source_trajectory = dynamic_cast<const drivers::replay_source&>(*source).recording();
    loop = std::thread([this] { io.run(); });
    if (start_source) start();
  }
  void start() { source->start(srv->sink()); }
  ~daemon_fixture() {
    source->stop();
    std::promise<void> stopped;
    boost::asio::post(io, [&] { srv->shutdown([&] { stopped.set_value(); }, 500ms); });
    stopped.get_future().wait_for(5s);
    io.stop();
    loop.join();
    srv.reset();
  }
  template <class F>
  auto on_loop(F f) {
    std::promise<decltype(f())> p;
    boost::asio::post(io, [&] { p.set_value(f()); });
    return p.get_future().get();
  }
  std::string logs() { return log_text->text(); }
  /// Waits (bounded) until the replay has played through and the session's END is out.
  ::testing::AssertionResult session_ended() {
    return test::wait_until([&] { return on_loop([&] { return srv->totals().session_ended; }); }, 20s,
                            "the session's END");
  }
  /// Waits (bounded) until `n` clients are connected.
  ::testing::AssertionResult clients_connected(std::uint64_t n) {
    return test::wait_until([&] { return on_loop([&] { return srv->totals().clients; }) == n; }, 10s,
                            std::to_string(n) + " clients connected");
  }
};

std::vector<std::uint8_t> session_bytes(const std::vector<protocol::record>& recs) {
  std::vector<std::uint8_t> out;
  for (const auto& r : recs) {
    if (!protocol::session_seq(r.body)) continue;
    auto b = protocol::encode_record(r.body);
    out.insert(out.end(), b->begin(), b->end());
  }
  return out;
}

TEST(Server, TwoRecordersEachDecodeTheWholeSessionWithinTheBound) {
  daemon_fixture d(test_config(), {}, false);
  test::test_client a(d.port), b(d.port);
  a.handshake();
  b.handshake();
  a.send(protocol::subscribe{protocol::delivery::record, {}});
  b.send(protocol::subscribe{protocol::delivery::record, {"*"}});
  ASSERT_TRUE(a.round_trip() && b.round_trip());  // both subscribed before the first frame
  d.start();
  auto ra = a.read_session();
  auto rb = b.read_session();
  for (auto* r : {&ra, &rb}) {
    auto s = test::decode_session(*r);
    ASSERT_TRUE(s.ended) << s.error << " " << d.logs();
    EXPECT_EQ(s.end->frames_in, d.source_trajectory.frames);
    EXPECT_EQ(s.end->frames_dropped, 0u);
    EXPECT_GT(s.gaps, 0u);
    const auto n = test::expect_matches(s, d.source_trajectory, d.cfg.codec.error_bound_mm);
    EXPECT_GT(n, d.source_trajectory.frames * d.source_trajectory.marker_count() * 9 / 10);
  }
  // Encoded once: both got the same bytes.
  EXPECT_EQ(session_bytes(ra), session_bytes(rb));
}

// A client that offers protocol version 2 gets the same session in version 2's compact records
// (docs/protocol.md §9.7): every record a version 1 client gets, a SYNC bare while it is in step,
// in far fewer bytes; a version 1 client beside it is served as before.
TEST(Server, AVersion2ClientGetsTheSameSessionInFewerBytes) {
  daemon_fixture d(test_config(), {}, false);
  test::test_client v1(d.port), v2(d.port);
  v2.offer_version = 2;
  EXPECT_EQ(v1.handshake().version, 1);
  EXPECT_EQ(v2.handshake().version, 2);
  v1.send(protocol::subscribe{protocol::delivery::record, {}});
  v2.send(protocol::subscribe{protocol::delivery::record, {}});
  ASSERT_TRUE(v1.round_trip() && v2.round_trip());
  d.start();
  const auto r1 = v1.read_session();
  const auto r2 = v2.read_session();
  ASSERT_EQ(r1.size(), r2.size());
  std::size_t bare = 0;
  for (std::size_t i = 0; i < r1.size(); ++i) {
    EXPECT_TRUE(test::same_record_or_bare(r2[i], r1[i])) << i;
    if (const auto* y = std::get_if<protocol::sync>(&r2[i].body); y && y->state.empty()) ++bare;
  }
  EXPECT_GT(bare, 0u);
  const auto s2 = test::decode_session(r2);
  ASSERT_TRUE(s2.ended) << s2.error;
  EXPECT_GT(test::expect_matches(s2, d.source_trajectory, d.cfg.codec.error_bound_mm), 0u);
  EXPECT_LT(v2.bytes_received * 10, v1.bytes_received * 8) << v2.bytes_received << " vs " << v1.bytes_received;
}

// The loop writes a waiting client's records straight onto its socket and leaves what the socket
// did not take to the client's writer. A recorder reading slowly through a tiny receive buffer
// (so that writes stop part-way through records, again and again) gets exactly the bytes of a
// fast one: no record cut, lost or interleaved with another.
TEST(Server, SlowRecorderBehindATinyBufferGetsTheSameBytesAsAFastOne) {
  auto cfg = test_config();
  cfg.delivery.client_queue_bytes = 16 << 10;  // the smallest send buffer the daemon sets
  cfg.delivery.stall_timeout = 10s;
  cfg.codec.error_bound_mm = 0.01;  // a session many times the buffers
  cfg.codec.sync_interval = 50ms;
  daemon_fixture d(cfg, {}, false);
  test::test_client fast(d.port), slow(d.port);
  fast.handshake();
  slow.handshake();
  ::setsockopt(slow.socket().native_handle(), SOL_SOCKET, SO_RCVBUF, std::array<int, 1>{4096}.data(), sizeof(int));
  fast.send(protocol::subscribe{protocol::delivery::record, {}});
  slow.send(protocol::subscribe{protocol::delivery::record, {}});
  ASSERT_TRUE(fast.round_trip() && slow.round_trip());  // both subscribed before the first frame
  d.start();
  auto rf = fast.read_session();
  std::vector<protocol::record> rs;
  const auto t0 = std::chrono::steady_clock::now();
  while (std::chrono::steady_clock::now() - t0 < 20s) {
    auto part = slow.read_session(4);
    if (part.empty()) break;
    rs.insert(rs.end(), part.begin(), part.end());
    if (std::holds_alternative<protocol::end>(rs.back().body)) break;
    std::this_thread::sleep_for(2ms);  // the slow reader is the behaviour under test
  }
  ASSERT_FALSE(rs.empty());
  ASSERT_TRUE(std::holds_alternative<protocol::end>(rs.back().body)) << d.logs();
  const auto s = test::decode_session(rs);
  ASSERT_TRUE(s.ended) << s.error;
  EXPECT_EQ(s.end->frames_in, d.source_trajectory.frames);
  EXPECT_EQ(session_bytes(rf), session_bytes(rs));
  EXPECT_GT(session_bytes(rs).size(), std::size_t(48) << 10);  // more than the two buffers hold
}

TEST(Server, LateRecorderGetsTheWholeSessionFromRetention) {
  daemon_fixture d(test_config());
  // The replay ends, then the recorder joins: everything is still retained (60 s).
  ASSERT_TRUE(d.session_ended()) << d.logs();
  test::test_client a(d.port);
  a.handshake();
  a.send(protocol::subscribe{protocol::delivery::record, {}});
  auto s = test::decode_session(a.read_session());
  ASSERT_TRUE(s.ended) << s.error;
  test::expect_matches(s, d.source_trajectory, d.cfg.codec.error_bound_mm);
}

// A version 2 viewer that joins late gets the DESCRIPTOR, a late-join SKIP and then a SYNC with
// its state (not bare: it is not in step), from which it decodes exactly what a version 1 viewer
// joining at the same point decodes, every sample within the bound. (Frames just after a SYNC
// that a channel's last knot before it spans are not decodable from the state, in either
// version: docs/protocol.md §4.14.)
TEST(Server, ALateVersion2ViewerStartsFromASyncWithItsState) {
  daemon_fixture d(test_config());
  ASSERT_TRUE(d.session_ended()) << d.logs();
  std::vector<protocol::record> got[2];
  for (const std::uint16_t version : {1, 2}) {
    test::test_client v(d.port);
    v.offer_version = version;
    ASSERT_EQ(v.handshake(protocol::role::viewer).version, version);
    v.send(protocol::subscribe{protocol::delivery::live, {}});
    got[version - 1] = v.read_session();
  }
  const auto& r = got[1];
  ASSERT_GE(r.size(), 3u);
  EXPECT_TRUE(std::holds_alternative<protocol::descriptor>(r[0].body));
  const auto* k = std::get_if<protocol::skip>(&r[1].body);
  ASSERT_NE(k, nullptr);
  EXPECT_EQ(k->reason, protocol::skip_reason::late_join);
  const auto* y = std::get_if<protocol::sync>(&r[2].body);
  ASSERT_NE(y, nullptr);
  EXPECT_FALSE(y->state.empty()) << "the first SYNC after a SKIP must carry its state";
  ASSERT_EQ(got[0].size(), r.size());
  const auto s1 = test::decode_session(got[0]);
  const auto s2 = test::decode_session(r);
  ASSERT_TRUE(s1.ended && s2.ended) << s1.error << s2.error;
  const auto& t = d.source_trajectory;
  const auto first = std::get<protocol::descriptor>(r[0].body).first_frame;
  std::size_t compared = 0;
  for (std::size_t f = static_cast<std::size_t>(y->frame - first); f < t.frames; ++f) {
    for (std::size_t m = 0; m < t.marker_count(); ++m) {
      const auto a = s1.decoder->sample(m, static_cast<std::int64_t>(f));
      const auto b = s2.decoder->sample(m, static_cast<std::int64_t>(f));
      ASSERT_EQ(a.has_value(), b.has_value()) << f << " " << m;
      if (!b) continue;
      ASSERT_TRUE(a->x == b->x && a->y == b->y && a->z == b->z) << f << " " << m;
      ASSERT_TRUE(t.is_valid(f, m)) << f << " " << m;
      EXPECT_LE(distance(*b, t.at(f, m)), d.cfg.codec.error_bound_mm * (1 + 1e-9));
      ++compared;
    }
  }
  EXPECT_GT(compared, 0u);  // a live join of an ended session starts at its last SYNC
}

TEST(Server, ResumeAfterTheEndIsToldTheSessionIsOver) {
  daemon_fixture d(test_config());
  ASSERT_TRUE(d.session_ended()) << d.logs();
  test::test_client a(d.port);
  const auto w = a.handshake();
  a.send(protocol::subscribe{protocol::delivery::record, {}});
  const auto all = a.read_session();
  ASSERT_FALSE(all.empty());
  ASSERT_TRUE(std::holds_alternative<protocol::end>(all.back().body));
  a.close();
  test::test_client again(d.port);
  again.handshake();
  again.send(protocol::resume{w.session, *protocol::session_seq(all.back().body), protocol::delivery::record, {}});
  EXPECT_TRUE(again.read_session().empty());
  ASSERT_TRUE(again.last_error.has_value()) << "no answer to a RESUME after END";
  EXPECT_EQ(again.last_error->code, static_cast<std::uint16_t>(protocol::error_code::bad_subscription));
  EXPECT_NE(again.last_error->message.find("session is over"), std::string::npos) << again.last_error->message;
}

TEST(Server, InterruptedRecorderResumesToAnIdenticalRecording) {
  auto cfg = test_config();
  cfg.source.replay_paced = true;
  cfg.source.replay_rate_hz = 1000;  // 661 frames in 0.66 s: the cut falls mid-session
  daemon_fixture d(cfg, {}, false);
  test::test_client whole(d.port), cut(d.port);
  whole.handshake();
  cut.handshake();
  whole.send(protocol::subscribe{protocol::delivery::record, {}});
  cut.send(protocol::subscribe{protocol::delivery::record, {}});
  ASSERT_TRUE(whole.round_trip() && cut.round_trip());  // both subscribed before the first frame
  d.start();
  auto first = cut.read_session(12);
  ASSERT_GE(first.size(), 12u) << d.logs() << cut.failure;
  cut.close();  // a network cut: the socket just goes
  const auto last_seq = *protocol::session_seq(first.back().body);
  ASSERT_TRUE(d.clients_connected(1)) << d.logs();  // the server saw the cut; the session goes on
  test::test_client again(d.port);
  auto w = again.handshake();
  again.send(protocol::resume{w.session, last_seq, protocol::delivery::record, {}});
  auto rest = again.read_session();
  std::vector<protocol::record> joined = first;
  joined.insert(joined.end(), rest.begin(), rest.end());
  auto all = whole.read_session();
  ASSERT_FALSE(rest.empty());
  EXPECT_EQ(*protocol::session_seq(rest.front().body), last_seq + 1);  // exactly what it missed
  EXPECT_EQ(session_bytes(joined), session_bytes(all));
  auto s = test::decode_session(joined);
  EXPECT_TRUE(s.ended) << s.error;
  test::expect_matches(s, d.source_trajectory, d.cfg.codec.error_bound_mm);
}

TEST(Server, ResumeBeyondRetentionIsServedFromTheSpool) {
  auto cfg = test_config();
  cfg.delivery.retention = 1s;
  cfg.delivery.retention_max_bytes = 4096;  // keeps little more than the newest SYNC on
  const test::temp_dir dir("server-spool-resume");
  cfg.spool.directory = dir.path;
  daemon_fixture d(cfg);
  ASSERT_TRUE(d.session_ended()) << d.logs();
  test::test_client a(d.port);
  auto w = a.handshake();
  // As if it had received only the DESCRIPTOR and the first SYNC before a long outage.
  a.send(protocol::resume{w.session, 1, protocol::delivery::record, {}});
  auto rest = a.read_session();
  ASSERT_FALSE(rest.empty());
  EXPECT_EQ(*protocol::session_seq(rest.front().body), 2u);  // no SKIP: the spool had it all
  for (const auto& r : rest) EXPECT_FALSE(std::holds_alternative<protocol::skip>(r.body));
  EXPECT_TRUE(std::holds_alternative<protocol::end>(rest.back().body));
}

TEST(Server, ResumeBeyondRetentionWithoutSpoolIsAnExplicitSkip) {
  auto cfg = test_config();
  cfg.delivery.retention = 1s;
  cfg.delivery.retention_max_bytes = 4096;
  daemon_fixture d(cfg);
  ASSERT_TRUE(d.session_ended()) << d.logs();
  test::test_client a(d.port);
  auto w = a.handshake();
  a.send(protocol::resume{w.session, 1, protocol::delivery::record, {}});
  auto rest = a.read_session();
  ASSERT_FALSE(rest.empty());
  ASSERT_TRUE(std::holds_alternative<protocol::skip>(rest.front().body));
  const auto& k = std::get<protocol::skip>(rest.front().body);
  EXPECT_EQ(k.seq_begin, 2u);
  EXPECT_EQ(k.reason, protocol::skip_reason::expired);
}

TEST(Server, AClientThatStopsReadingDelaysNobodyAndIsDisconnected) {
  auto cfg = test_config();
  cfg.source.replay_loop = true;  // an endless session, as fast as the daemon takes it
  cfg.delivery.client_queue_bytes = 64 << 10;
  daemon_fixture d(cfg, {}, false);
  test::test_client stalled(d.port), reader(d.port);
  stalled.handshake();
  reader.handshake();
  ::setsockopt(stalled.socket().native_handle(), SOL_SOCKET, SO_RCVBUF, std::array<int, 1>{4096}.data(), sizeof(int));
  stalled.send(protocol::subscribe{protocol::delivery::record, {}});
  reader.send(protocol::subscribe{protocol::delivery::record, {}});
  ASSERT_TRUE(stalled.round_trip() && reader.round_trip());  // both subscribed before the first frame
  d.start();
  // The reader keeps receiving the session while the stalled client reads nothing. (The bound
  // is generous: under a sanitizer on a busy machine the daemon makes records several times more
  // slowly; the loop ends as soon as both have happened.)
  const auto t0 = std::chrono::steady_clock::now();
  std::size_t got = 0;
  bool stalled_dropped = false;
  while (std::chrono::steady_clock::now() - t0 < 40s) {
    got += reader.read_session(200).size();
    stalled_dropped = d.on_loop([&] { return d.srv->totals().clients_dropped_slow; }) > 0;
    if (stalled_dropped && got > 5000) break;
  }
  EXPECT_TRUE(stalled_dropped) << d.logs();
  EXPECT_GT(got, 5000u);
  const auto t = d.on_loop([&] { return d.srv->totals(); });
  EXPECT_EQ(t.frames_dropped, 0u);
  EXPECT_EQ(t.host_overflow_frames, 0u);
  EXPECT_NE(d.logs().find("stall timeout"), std::string::npos);
  // The looping replay has played its recording many times over; stopping it is not its end.
  d.source->stop();
  const auto after = d.on_loop([&] { return d.srv->totals(); });
  EXPECT_FALSE(after.session_ended) << d.logs();
}

TEST(Server, SlowLiveViewerGetsSkipsNotStalls) {
  auto cfg = test_config();
  cfg.source.replay_loop = true;
  cfg.delivery.client_queue_bytes = 16 << 10;
  cfg.delivery.stall_timeout = 10s;
  daemon_fixture d(cfg, {}, false);
  test::test_client viewer(d.port);
  viewer.handshake(protocol::role::viewer);
  ::setsockopt(viewer.socket().native_handle(), SOL_SOCKET, SO_RCVBUF, std::array<int, 1>{4096}.data(), sizeof(int));
  viewer.send(protocol::subscribe{protocol::delivery::live, {}});
  d.start();
  std::size_t skips = 0;
  protocol::session_validator v;
  const auto t0 = std::chrono::steady_clock::now();
  while (skips < 3 && std::chrono::steady_clock::now() - t0 < 10s) {
    std::this_thread::sleep_for(2ms);  // a reader slower than the session
    auto r = viewer.next();
    if (!r) break;
    ASSERT_TRUE(v.check(r->body).ok()) << v.check(r->body).err().message;
    if (std::holds_alternative<protocol::skip>(r->body) &&
        std::get<protocol::skip>(r->body).reason == protocol::skip_reason::live_policy) {
      ++skips;
    }
  }
  EXPECT_GE(skips, 1u) << d.logs();
}

void expect_rejected(daemon_fixture& d, const std::function<void(test::test_client&)>& attack,
                     std::optional<protocol::error_code> code) {
  test::test_client c(d.port);
  attack(c);
  std::optional<protocol::error_record> err;
  for (;;) {
    auto r = c.next();
    if (!r) break;
    if (auto* e = std::get_if<protocol::error_record>(&r->body)) err = *e;
  }
  if (code) {
    ASSERT_TRUE(err.has_value()) << d.logs();
    EXPECT_EQ(err->code, static_cast<std::uint16_t>(*code)) << err->message;
  }
}

TEST(Server, MalformedClientsAreRejectedAndOthersKeepBeingServed) {
  auto cfg = test_config();
  const auto token = std::vector<std::uint8_t>{'s', 'e', 'c', 'r', 'e', 't'};
  daemon_fixture d(cfg, token, false);
  test::test_client good(d.port);
  good.handshake(protocol::role::recorder, token);
  good.send(protocol::subscribe{protocol::delivery::record, {}});

  // Garbage instead of a preamble.
  expect_rejected(d, [](test::test_client& c) {
    (void)c.next();
    c.send_bytes(std::vector<std::uint8_t>(64, 0x5a));
  }, protocol::error_code::unsupported_version);
  // A record header announcing 1 GiB.
  expect_rejected(d, [](test::test_client& c) {
    (void)c.next();
    c.send_preamble();
    c.send_bytes({0x02, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x40});
  }, protocol::error_code::malformed);
  // A bad CRC.
  expect_rejected(d, [](test::test_client& c) {
    (void)c.next();
    c.send_preamble();
    auto b = *protocol::encode_record(protocol::hello{});
    b.back() ^= 0xff;
    c.send_bytes(b);
  }, protocol::error_code::malformed);
  // Versions the server does not speak.
  expect_rejected(d, [&](test::test_client& c) {
    (void)c.next();
    c.send_preamble();
    protocol::hello h;
    h.min_version = 7;
    h.max_version = 9;
    c.send(h);
  }, protocol::error_code::unsupported_version);
  // A wrong token, and none at all.
  expect_rejected(d, [](test::test_client& c) {
    try {
      c.handshake(protocol::role::recorder, {'w', 'r', 'o', 'n', 'g'});
    } catch (const std::exception&) {
    }
  }, std::nullopt);
  {
    test::test_client c(d.port);
    EXPECT_THROW(c.handshake(protocol::role::recorder, {'w', 'r', 'o', 'n', 'g'}), std::runtime_error);
    ASSERT_TRUE(c.last_error.has_value());
    EXPECT_EQ(c.last_error->code, static_cast<std::uint16_t>(protocol::error_code::auth_failed));
  }
  {
    test::test_client c(d.port);
    EXPECT_THROW(c.handshake(protocol::role::recorder, {}), std::runtime_error);
    ASSERT_TRUE(c.last_error.has_value());
    EXPECT_EQ(c.last_error->code, static_cast<std::uint16_t>(protocol::error_code::auth_failed));
  }
  // A record out of turn.
  expect_rejected(d, [](test::test_client& c) {
    (void)c.next();
    c.send_preamble();
    c.send(protocol::subscribe{});
  }, protocol::error_code::unexpected_record);
  // A viewer asking for lossless delivery.
  expect_rejected(d, [&](test::test_client& c) {
    c.handshake(protocol::role::viewer, token);
    c.send(protocol::subscribe{protocol::delivery::record, {}});
  }, protocol::error_code::forbidden);
  // Slowloris: a preamble, then a HELLO one byte at a time, too slowly.
  expect_rejected(d, [](test::test_client& c) {
    (void)c.next();
    c.send_preamble();
    auto b = *protocol::encode_record(protocol::hello{});
    for (std::size_t i = 0; i < 3; ++i) {
      c.send_bytes({b[i]});
      std::this_thread::sleep_for(200ms);  // the slowness is the attack under test
    }
  }, protocol::error_code::timeout);

  // The good client was served all along.
  d.start();
  auto s = test::decode_session(good.read_session());
  EXPECT_TRUE(s.ended) << s.error;
  test::expect_matches(s, d.source_trajectory, d.cfg.codec.error_bound_mm);
  const auto logs = d.logs();
  EXPECT_NE(logs.find("authentication failed"), std::string::npos);
  EXPECT_NE(logs.find("malformed input"), std::string::npos);
}

TEST(Server, StatsPingAndHeartbeat) {
  daemon_fixture d(test_config());
  ASSERT_TRUE(d.session_ended()) << d.logs();
  test::test_client c(d.port);
  c.handshake(protocol::role::viewer);
  c.send(protocol::stats_request{});
  c.send(protocol::ping{42, 1234});
  c.send(protocol::heartbeat{7, false});
  bool stats = false, pong = false, hb = false;
  for (int i = 0; i < 10 && !(stats && pong && hb); ++i) {
    auto r = c.next();
    ASSERT_TRUE(r.has_value());
    if (auto* s = std::get_if<protocol::stats>(&r->body)) {
      stats = true;
      std::map<std::string, double> m;
      for (const auto& e : s->entries) m[e.name] = e.value;
      EXPECT_EQ(m["frames_in"], double(d.source_trajectory.frames));
      EXPECT_EQ(m["frames_dropped"], 0.0);
      EXPECT_GT(m["compression_ratio"], 1.0);
      EXPECT_GT(m["knots_out"], 0.0);
      EXPECT_EQ(m["clients"], 1.0);
      // The bound as configured, and the error the encoder measured: positive, within it.
      EXPECT_EQ(m["error_bound_mm"], d.cfg.codec.error_bound_mm);
      EXPECT_GT(m["max_error_mm"], 0.0);
      EXPECT_LE(m["max_error_mm"], d.cfg.codec.error_bound_mm);
      // A replay has no packet layer: the driver's counters are zero, and they are there.
      EXPECT_EQ(m.count("crc_errors"), 1u);
      EXPECT_EQ(m["crc_errors"], 0.0);
      EXPECT_EQ(m["device.frames_dropped"], 0.0);
      EXPECT_EQ(m["device.connects"], 1.0);
      // The daemon's own timings: frames that made records were timed, in order p50 <= p99 <= max.
      EXPECT_GT(m["processing_us_p50"], 0.0);
      EXPECT_LE(m["processing_us_p50"], m["processing_us_p99"]);
      EXPECT_LE(m["processing_us_p99"], m["processing_us_max"]);
      EXPECT_EQ(m.count("delivery_us_p99"), 1u);
    }
    if (auto* p = std::get_if<protocol::pong>(&r->body)) {
      pong = p->id == 42 && p->origin_ns == 1234;
    }
    if (auto* h = std::get_if<protocol::heartbeat>(&r->body)) hb = h->counter == 7 && h->reply;
  }
  EXPECT_TRUE(stats && pong && hb);
  const auto text = d.on_loop([&] { return d.srv->metrics_text(); });
  EXPECT_NE(text.find("knotstream_frames_in_total " + std::to_string(d.source_trajectory.frames)), std::string::npos) << text;
}

TEST(Server, PrometheusEndpointServesTheCounters) {
  auto cfg = test_config();
  cfg.listen.metrics_enabled = true;  // any free port
  daemon_fixture d(cfg);
  ASSERT_TRUE(d.session_ended()) << d.logs();
  boost::asio::io_context io;
  boost::asio::ip::tcp::socket s(io);
  s.connect({boost::asio::ip::make_address("127.0.0.1"), d.srv->metrics_port()});
  const std::string req = "GET /metrics HTTP/1.0\r\nHost: x\r\n\r\n";
  boost::asio::write(s, boost::asio::buffer(req));
  std::string resp;
  boost::system::error_code ec;
  std::array<char, 4096> buf{};
  while (!ec) {
    const auto n = s.read_some(boost::asio::buffer(buf), ec);
    resp.append(buf.data(), n);
  }
  EXPECT_EQ(resp.rfind("HTTP/1.0 200 OK", 0), 0u) << resp;
  EXPECT_NE(resp.find("# TYPE knotstream_frames_in_total counter"), std::string::npos);
  EXPECT_NE(resp.find("knotstream_frames_in_total " + std::to_string(d.source_trajectory.frames)), std::string::npos) << resp;
  EXPECT_NE(resp.find("knotstream_compression_ratio "), std::string::npos);
  EXPECT_NE(resp.find("knotstream_error_bound_mm " + std::to_string(int(cfg.codec.error_bound_mm))), std::string::npos) << resp;
  EXPECT_NE(resp.find("knotstream_max_error_mm "), std::string::npos);
  EXPECT_NE(resp.find("knotstream_crc_errors_total 0"), std::string::npos);
  EXPECT_NE(resp.find("knotstream_device_frames_dropped_total 0"), std::string::npos);
}

TEST(Server, ShutdownSendsEndToEveryClientAndClosesTheSpool) {
  auto cfg = test_config();
  cfg.source.replay_loop = true;
  cfg.source.replay_paced = true;
  cfg.source.replay_rate_hz = 1000;
  const test::temp_dir dir("server-spool-end");
  cfg.spool.directory = dir.path;
  auto d = std::make_unique<daemon_fixture>(cfg, std::vector<std::uint8_t>{}, false);
  test::test_client c(d->port);
  c.handshake();
  c.send(protocol::subscribe{protocol::delivery::record, {}});
  d->start();
  auto reading = std::async(std::launch::async, [&] { return c.read_session(); });
  // Mid-session: KNOTS have gone out (the replay loops: the session never ends by itself).
  ASSERT_TRUE(test::wait_until([&] { return d->on_loop([&] { return d->srv->totals().knots; }) > 0; }, 10s,
                               "the first KNOTS"));
  d.reset();  // shutdown: END to the client, spool closed
  auto rest = reading.get();
  ASSERT_FALSE(rest.empty());
  ASSERT_TRUE(std::holds_alternative<protocol::end>(rest.back().body));
  EXPECT_EQ(std::get<protocol::end>(rest.back().body).reason, protocol::end_reason::shutdown);
  // The spool reads back whole, ending with the same END.
  std::size_t files = 0;
  for (const auto& f : std::filesystem::directory_iterator(dir.path)) {
    auto rec = protocol::read_recording(test::read_bytes(f.path()));
    EXPECT_FALSE(rec.failure.has_value()) << rec.failure->describe();
    EXPECT_EQ(rec.discarded_bytes, 0u);
    ASSERT_FALSE(rec.records.empty());
    EXPECT_TRUE(std::holds_alternative<protocol::end>(rec.records.back().body));
    ++files;
  }
  EXPECT_EQ(files, 1u);
}

// An IPv6 listener on `::` takes IPv4 clients too (as ::ffff:a.b.c.d): without a token, IPv4
// loopback is loopback in that form as well (issue #23: it was refused as non-loopback).
TEST(Server, AListenerOnTheIpv6AnyAddressAcceptsIpv4Loopback) {
  {
    boost::asio::io_context io;
    boost::asio::ip::tcp::acceptor probe(io);
    boost::system::error_code ec;
    probe.open(boost::asio::ip::tcp::v6(), ec);
    if (!ec) probe.bind({boost::asio::ip::address_v6::any(), 0}, ec);
    if (ec) GTEST_SKIP() << "no IPv6 on this machine: " << ec.message();
  }
  auto cfg = test_config();
  cfg.listen.address = "::";
  daemon_fixture d(cfg);
  test::test_client c(d.port);  // connects to 127.0.0.1
  const auto w = c.handshake(protocol::role::viewer);
  EXPECT_GE(w.version, 1u);
  c.send(protocol::stats_request{});
  std::optional<protocol::stats> stats;
  for (int i = 0; i < 10 && !stats; ++i) {
    auto r = c.next();
    ASSERT_TRUE(r.has_value()) << d.logs();
    if (auto* e = std::get_if<protocol::error_record>(&r->body)) FAIL() << "ERROR " << e->code << ": " << e->message;
    if (auto* s = std::get_if<protocol::stats>(&r->body)) stats = *s;
  }
  ASSERT_TRUE(stats.has_value());
  EXPECT_EQ(d.logs().find("only loopback clients are accepted"), std::string::npos) << d.logs();
}

// Connections that never send a HELLO (more of them than delivery.max_clients) do not keep a
// client out: they have their own budget, and a new connection beyond it closes the oldest
// (issue #23: 70 of them kept the client table full and a `stats` was refused 3 times of 3).
TEST(Server, IdleConnectionsInTheirHandshakeDoNotKeepAClientOut) {
  auto cfg = test_config();
  cfg.delivery.handshake_timeout = 60s;  // the idle connections must not time out during the test
  daemon_fixture d(cfg);
  ASSERT_TRUE(d.session_ended()) << d.logs();
  const std::size_t idle_count = cfg.delivery.max_clients + 6;
  boost::asio::io_context io;
  std::vector<boost::asio::ip::tcp::socket> idle;
  for (std::size_t i = 0; i < idle_count; ++i) {
    idle.emplace_back(io);
    idle.back().connect({boost::asio::ip::make_address("127.0.0.1"), d.port});
  }
  // The daemon accepts in order: the client below comes after every idle connection.
  test::test_client c(d.port);
  c.handshake(protocol::role::viewer);
  c.send(protocol::stats_request{});
  std::optional<protocol::stats> stats;
  for (int i = 0; i < 10 && !stats; ++i) {
    auto r = c.next();
    ASSERT_TRUE(r.has_value()) << d.logs();
    if (auto* s = std::get_if<protocol::stats>(&r->body)) stats = *s;
  }
  ASSERT_TRUE(stats.has_value());
  std::map<std::string, double> m;
  for (const auto& e : stats->entries) m[e.name] = e.value;
  // All from one address: each beyond the per-address budget closed the oldest; the client itself
  // is past its HELLO, so the rest of that budget is still held by idle connections.
  const double per_address = cfg.listen.max_handshaking_per_address;
  EXPECT_EQ(m["handshakes_evicted"], double(idle_count + 1) - per_address) << d.logs();
  EXPECT_EQ(m["clients.handshaking"], per_address - 1);
  EXPECT_EQ(m["clients_rejected"], 0.0);
}

// A client that subscribes and never reads is disconnected about the stall timeout after its own
// receive buffer filled, however much the daemon's send buffer could still take: the timeout is
// about bytes the client has not acknowledged (issue #23: ≈ 2 MiB of socket buffer hid a client
// that read nothing for 30 s at 2.4 KB/s). Here the session makes a few KB/s and the daemon's
// send buffer is the default (delivery.client_queue_bytes 1 MiB: 2 MiB in the kernel); the
// client's receive buffer is small, so that what the test measures is the daemon's side (a
// client's own buffer is acknowledged by its kernel, read or not: docs/operations.md).
TEST(Server, AClientThatNeverReadsIsDroppedAtTheStallTimeoutNotWhenTheSendBufferIsFull) {
  auto cfg = test_config();
  cfg.source.replay_loop = true;
  cfg.source.replay_paced = true;
  cfg.source.replay_rate_hz = 1000;
  cfg.delivery.stall_timeout = 1s;
  daemon_fixture d(cfg, {}, false);
  test::test_client stalled(d.port), reader(d.port);
  stalled.handshake();
  reader.handshake();
  ::setsockopt(stalled.socket().native_handle(), SOL_SOCKET, SO_RCVBUF, std::array<int, 1>{4096}.data(), sizeof(int));
  stalled.send(protocol::subscribe{protocol::delivery::record, {}});
  reader.send(protocol::subscribe{protocol::delivery::record, {}});
  ASSERT_TRUE(stalled.round_trip() && reader.round_trip());
  d.start();
  const auto t0 = std::chrono::steady_clock::now();
  std::uint64_t dropped = 0;
  // Generous: the condition ends the loop; the bound is only there for a daemon that never drops it.
  while (dropped == 0 && std::chrono::steady_clock::now() - t0 < 40s) {
    (void)reader.read_session(50);
    dropped = d.on_loop([&] { return d.srv->totals().clients_dropped_slow; });
  }
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_EQ(dropped, 1u) << d.logs();
  EXPECT_NE(d.logs().find("stall timeout"), std::string::npos);
  // The session's rate, as the reader got it: the daemon's send buffer alone would have hidden
  // the stall for longer than the loop's bound.
  const double rate = double(reader.bytes_received) / seconds;
  std::printf("session %.0f B/s; the stalled client was dropped after %.1f s\n", rate, seconds);
  EXPECT_LT(rate * 40.0, double(2u << 20)) << "the session is too fast for this test to tell";
  // The reader, which reads, is still served.
  EXPECT_FALSE(reader.read_session(20).empty());
  EXPECT_EQ(d.on_loop([&] { return d.srv->totals().clients_dropped_slow; }), 1u);
}

// SYNC_REQUESTs, however many, reach the requester only: the session (a recorder's stream, the
// spool) has exactly the records it has without them, and the requester's next SYNCs come with
// their state (issue #23: 24 410 requests in 10 s put 2 436 SYNCs into the session, 11× the spool).
// A session's records as far as they do not depend on the session id or the clocks: type and seq
// of each, and the codec's bytes (KNOTS payloads, SYNC states; hashed, to keep a failure short).
std::string digest(std::span<const std::uint8_t> b) {
  return std::to_string(std::hash<std::string_view>{}(std::string_view(reinterpret_cast<const char*>(b.data()), b.size())));
}

std::vector<std::string> session_shape(const std::vector<protocol::record>& recs) {
  std::vector<std::string> out;
  for (const auto& r : recs) {
    const auto seq = protocol::session_seq(r.body);
    if (!seq) continue;
    std::string s = std::to_string(static_cast<int>(protocol::type_of(r.body))) + ":" + std::to_string(*seq);
    if (const auto* k = std::get_if<protocol::knots>(&r.body)) s += ":" + digest(k->payload);
    if (const auto* y = std::get_if<protocol::sync>(&r.body)) s += ":" + std::to_string(y->frame) + ":" + digest(y->state);
    out.push_back(std::move(s));
  }
  return out;
}

struct sync_flood_run {
  std::vector<std::string> recorder_session;  // session_shape() of what the recorder got
  std::size_t spool_records = 0;
  std::size_t viewer_syncs = 0, viewer_syncs_with_state = 0, requests_sent = 0;
  std::map<std::string, double> viewer_stats;
  std::string failure;
};

sync_flood_run run_sync_flood(const config& base, bool flood) {
  sync_flood_run out;
  const test::temp_dir dir(flood ? "sync-flood" : "sync-quiet");
  auto cfg = base;
  cfg.spool.directory = dir.path;
  {
    daemon_fixture d(cfg, {}, false);
    test::test_client recorder(d.port), viewer(d.port);
    recorder.handshake();
    viewer.offer_version = 2;  // a SYNC goes bare to a version 2 client in step unless it asked
    viewer.handshake(protocol::role::viewer);
    recorder.send(protocol::subscribe{protocol::delivery::record, {}});
    viewer.send(protocol::subscribe{protocol::delivery::live, {}});
    if (!recorder.round_trip() || !viewer.round_trip()) {
      out.failure = "no PONG";
      return out;
    }
    d.start();
    auto recorded = std::async(std::launch::async, [&] { return recorder.read_session(); });
    protocol::session_validator v;
    bool ended = false;
    while (!ended) {
      auto r = viewer.next();
      if (!r) {
        out.failure = "the viewer's stream stopped before END: " + viewer.failure + "\n" + d.logs();
        break;
      }
      if (auto ok = v.check(r->body); !ok) {
        out.failure = "the viewer's stream is invalid: " + ok.err().message;
        break;
      }
      if (const auto* y = std::get_if<protocol::sync>(&r->body)) {
        out.viewer_syncs += 1;
        out.viewer_syncs_with_state += y->state.empty() ? 0 : 1;
      }
      ended = std::holds_alternative<protocol::end>(r->body);
      if (flood && !ended) {
        for (int i = 0; i < 10; ++i) viewer.send(protocol::sync_request{});
        out.requests_sent += 10;
      }
    }
    viewer.send(protocol::stats_request{});
    while (auto r = viewer.next()) {
      if (const auto* st = std::get_if<protocol::stats>(&r->body)) {
        for (const auto& e : st->entries) out.viewer_stats[e.name] = e.value;
        break;
      }
    }
    out.recorder_session = session_shape(recorded.get());
  }  // shutdown: the spool is closed
  for (const auto& f : std::filesystem::directory_iterator(dir.path)) {
    const auto rec = protocol::read_recording(test::read_bytes(f.path()));
    for (const auto& r : rec.records) out.spool_records += protocol::session_seq(r.body) ? 1 : 0;
  }
  return out;
}

TEST(Server, SyncRequestsReachTheRequesterOnlyAndAreRateLimited) {
  auto cfg = test_config();
  cfg.source.replay_paced = true;  // the session lasts as long as the recording: requests arrive during it
  auto quiet = run_sync_flood(cfg, false);
  ASSERT_TRUE(quiet.failure.empty()) << quiet.failure;
  auto flood = run_sync_flood(cfg, true);
  ASSERT_TRUE(flood.failure.empty()) << flood.failure;
  std::printf("%zu SYNC_REQUESTs: %g honoured, %g ignored; the requester got %zu of %zu SYNCs with their state "
              "(%zu of %zu without requests); session %zu records in both\n",
              flood.requests_sent, flood.viewer_stats["sync_requests"], flood.viewer_stats["sync_requests_ignored"],
              flood.viewer_syncs_with_state, flood.viewer_syncs, quiet.viewer_syncs_with_state, quiet.viewer_syncs,
              flood.spool_records);
  // The session is the same, record for record, the codec's bytes included (the replay is
  // deterministic; the session id and the clocks are not).
  ASSERT_FALSE(quiet.recorder_session.empty());
  EXPECT_EQ(flood.recorder_session, quiet.recorder_session);
  EXPECT_EQ(flood.spool_records, quiet.spool_records);
  EXPECT_GT(flood.spool_records, 0u);
  EXPECT_EQ(flood.viewer_syncs, quiet.viewer_syncs);
  // The requester got its SYNCs with their state; without requests, a version 2 client in step
  // gets them bare but for its first (and seek points).
  EXPECT_GT(flood.viewer_syncs_with_state, quiet.viewer_syncs_with_state);
  EXPECT_GE(flood.viewer_syncs_with_state * 2, flood.viewer_syncs);
  // Every request counted, the excess as ignored.
  EXPECT_GT(flood.viewer_stats["sync_requests"], 0.0);
  EXPECT_GT(flood.viewer_stats["sync_requests_ignored"], 0.0);
  EXPECT_EQ(flood.viewer_stats["sync_requests"] + flood.viewer_stats["sync_requests_ignored"], double(flood.requests_sent));
  EXPECT_EQ(quiet.viewer_stats["sync_requests"], 0.0);
}

}  // namespace
}  // namespace knotstream::daemon
