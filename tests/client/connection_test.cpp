// The client against a minimal in-test server on 127.0.0.1 (port 0) that speaks the protocol
// with the protocol library's encoder: handshake with a token, subscribe, heartbeats, a cut
// connection resumed exactly, auth failure, a new session, a silent server.
#include <gtest/gtest.h>

#include <boost/asio/as_tuple.hpp>
#include <boost/asio/co_spawn.hpp>
#include <boost/asio/detached.hpp>
#include <boost/asio/executor_work_guard.hpp>
#include <boost/asio/experimental/awaitable_operators.hpp>
#include <boost/asio/io_context.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/steady_timer.hpp>
#include <boost/asio/use_awaitable.hpp>
#include <boost/asio/write.hpp>

#include <future>
#include <thread>

#include "knotstream/client/auth.hpp"
#include "knotstream/client/connection.hpp"
#include "knotstream/protocol/encoder.hpp"
#include "knotstream/protocol/handshake.hpp"
#include "knotstream/protocol/record_decoder.hpp"
#include "knotstream/test/wait.hpp"

namespace knotstream::client {
namespace {

namespace asio = boost::asio;
namespace proto = knotstream::protocol;
using asio::awaitable;
using asio::ip::tcp;
using namespace asio::experimental::awaitable_operators;
using namespace std::chrono_literals;
constexpr auto k_tuple = asio::as_tuple(asio::use_awaitable);
constexpr auto k_test_bound = 20s;  // a hang guard, not a timing assertion

// RAII: runs an io_context on its own thread; always stops and joins it. Declared after every
// object the io_context's handlers use, so it is destroyed (and the thread gone) first.
struct io_runner {
  explicit io_runner(asio::io_context& c) : ioc(c), guard(c.get_executor()), thread([this] { ioc.run(); }) {}
  ~io_runner() {
    guard.reset();
    ioc.stop();
    thread.join();
  }
  asio::io_context& ioc;
  asio::executor_work_guard<asio::io_context::executor_type> guard;
  std::thread thread;
};

// One accepted connection of the fake server.
struct peer {
  explicit peer(tcp::socket s) : socket(std::move(s)) {}
  tcp::socket socket;
  proto::record_decoder decoder{{.expect_preamble = true, .validate_session = false}};
  std::vector<proto::record> queue;
  std::size_t pos = 0;

  awaitable<std::optional<proto::record>> next(std::chrono::milliseconds timeout = 5000ms) {
    std::vector<std::uint8_t> buf(4096);
    while (pos == queue.size()) {
      asio::steady_timer t(socket.get_executor(), timeout);
      auto r = co_await (socket.async_read_some(asio::buffer(buf), k_tuple) || t.async_wait(k_tuple));
      if (r.index() == 1) co_return std::nullopt;
      auto [ec, n] = std::get<0>(r);
      if (ec) co_return std::nullopt;
      if (decoder.feed(std::span(buf).first(n), queue).status == proto::decode_status::error) co_return std::nullopt;
    }
    co_return queue[pos++];
  }
  template <class T>
  awaitable<std::optional<T>> expect() {
    auto r = co_await next();
    if (!r) co_return std::nullopt;
    if (auto* v = std::get_if<T>(&r->body)) co_return *v;
    co_return std::nullopt;
  }
  awaitable<void> send(std::vector<std::uint8_t> bytes) {
    co_await asio::async_write(socket, asio::buffer(bytes), k_tuple);
  }
  awaitable<void> send(const proto::message& m, std::uint16_t flags = 0) {
    std::vector<std::uint8_t> bytes = *proto::encode_record(m, flags);
    co_await send(std::move(bytes));
  }
};

proto::session_id make_session(std::uint8_t v) {
  proto::session_id s{};
  s.fill(v);
  return s;
}

proto::descriptor make_descriptor(std::uint64_t seq, proto::session_id s) {
  proto::descriptor d;
  d.seq = seq;
  d.session = s;
  d.epoch = 1;
  d.rate_hz = 100;
  d.error_bound_mm = 0.5;
  d.labels = {"LASI", "RASI"};
  d.codec_descriptor = {1, 2, 3};
  return d;
}

struct fake_server {
  explicit fake_server(asio::io_context& ioc) : acceptor(ioc, tcp::endpoint(asio::ip::make_address("127.0.0.1"), 0)) {}
  tcp::acceptor acceptor;
  std::string token;  // empty: no auth
  proto::session_id session = make_session(7);
  proto::nonce server_nonce = random_nonce();

  std::uint16_t port() const { return acceptor.local_endpoint().port(); }

  awaitable<std::unique_ptr<peer>> accept() {
    auto [ec, s] = co_await acceptor.async_accept(k_tuple);
    if (ec) co_return nullptr;
    co_return std::make_unique<peer>(std::move(s));
  }

  // Runs the server side of the handshake; returns the client's HELLO, or nullopt.
  awaitable<std::optional<proto::hello>> handshake(peer& p, bool accept_proof = true) {
    std::vector<std::uint8_t> out;
    proto::encode_preamble(out);
    (void)proto::encode(proto::challenge{1, 1, session, server_nonce, !token.empty(), "fake"}, out);
    co_await p.send(std::move(out));
    auto hello = co_await p.expect<proto::hello>();
    if (!hello) co_return std::nullopt;
    if (!token.empty()) {
      const auto expected = client_proof(token, server_nonce, hello->client_nonce, session, hello->client_role,
                                         hello->client_name);
      if (!accept_proof || !proto::proofs_equal(expected, hello->proof)) {
        {  // named: GCC 12 mis-destroys temporaries inside co_await expressions
          const proto::message msg = proto::error_record{std::uint16_t(proto::error_code::auth_failed), "bad proof"};
          co_await p.send(msg);
        }
        co_return std::nullopt;
      }
    }
    proto::welcome w{1, hello->capabilities, session, 1, 123, 456, {}};
    if (!token.empty()) w.proof = server_proof(token, server_nonce, hello->client_nonce, session, hello->client_role);
    co_await p.send(w);
    co_return hello;
  }
};

// Records and states seen by the client, and a future that completes when it stops.
struct observer {
  std::mutex m;
  std::vector<proto::record> records;
  std::vector<std::pair<connection_state, std::string>> states;
  std::promise<std::string> stopped;
  std::atomic<bool> done{false};

  client_handler handler() {
    return client_handler{
        [this](const proto::record& r) {
          std::lock_guard l(m);
          records.push_back(r);
        },
        [this](connection_state s, const std::string& why) {
          std::lock_guard l(m);
          states.emplace_back(s, why);
          if (s == connection_state::stopped && !done.exchange(true)) stopped.set_value(why);
        },
        nullptr};
  }
};

client_options options_for(const fake_server& server) {
  client_options o;
  o.port = server.port();
  o.client_name = "test-recorder";
  o.client_role = proto::role::recorder;
  o.backoff_initial = 10ms;
  o.backoff_max = 50ms;
  return o;
}

TEST(Connection, HandshakeSubscribeHeartbeatAndExactResumeAfterACut) {
  asio::io_context ioc;
  fake_server server(ioc);
  server.token = "s3cret";
  std::promise<std::string> server_result;

  asio::co_spawn(ioc, [&]() -> awaitable<void> {
    std::string problem;
    {  // First connection: descriptor, sync, two batches, a heartbeat, then a cut mid-record.
      auto p = co_await server.accept();
      auto hello = co_await server.handshake(*p);
      if (!hello || hello->client_role != proto::role::recorder || hello->client_name != "test-recorder") problem += "hello;";
      auto sub = co_await p->expect<proto::subscribe>();
      const std::vector<std::string> want_patterns{"L*"};
      if (!sub || sub->delivery_class != proto::delivery::record || sub->patterns != want_patterns) problem += "subscribe;";
      {  // named: GCC 12 mis-destroys temporaries inside co_await expressions
        const proto::message msg = make_descriptor(1, server.session);
        co_await p->send(msg);
      }
      const proto::message m2 = proto::sync{2, 1, 0, {9, 9}};
      const proto::message m3 = proto::knots{3, 1, 0, 10, {1}};
      const proto::message m4 = proto::knots{4, 1, 10, 20, {2}};
      co_await p->send(m2);
      co_await p->send(m3);
      co_await p->send(m4);
      {  // named: GCC 12 mis-destroys temporaries inside co_await expressions
        const proto::message msg = proto::heartbeat{77, false};
        co_await p->send(msg);
      }
      auto reply = co_await p->expect<proto::heartbeat>();
      if (!reply || reply->counter != 77 || !reply->reply) problem += "heartbeat;";
      const proto::message m5 = proto::knots{5, 1, 20, 30, {3}};
      auto partial = *proto::encode_record(m5);
      partial.resize(partial.size() / 2);
      co_await p->send(std::move(partial));
      p->socket.close();
    }
    {  // Second connection: RESUME after 4; resend 5, skip 6-7, then 8 and END.
      auto p = co_await server.accept();
      if (!(co_await server.handshake(*p))) problem += "handshake2;";
      auto res = co_await p->expect<proto::resume>();
      if (!res || res->session != server.session || res->last_seq != 4) problem += "resume;";
      const proto::message m5 = proto::knots{5, 1, 20, 30, {3}};
      const proto::message m8 = proto::knots{8, 1, 50, 60, {4}};
      co_await p->send(m5, proto::k_flag_resent);
      {  // named: GCC 12 mis-destroys temporaries inside co_await expressions
        const proto::message msg = proto::skip{6, 8, proto::skip_reason::expired};
        co_await p->send(msg);
      }
      co_await p->send(m8);
      {  // named: GCC 12 mis-destroys temporaries inside co_await expressions
        const proto::message msg = proto::end{9, proto::end_reason::source_ended, 60, 0, 4, 4};
        co_await p->send(msg);
      }
      (void)co_await p->next(2000ms);  // let the client close first
    }
    server_result.set_value(problem);
  }, asio::detached);

  observer obs;
  auto opts = options_for(server);
  opts.token = "s3cret";
  opts.channels = {"L*"};
  connection client(ioc.get_executor(), opts, obs.handler());
  io_runner io(ioc);
  client.start();

  auto stopped = obs.stopped.get_future();
  ASSERT_EQ(stopped.wait_for(k_test_bound), std::future_status::ready);
  EXPECT_EQ(stopped.get(), "session ended");
  auto server_done = server_result.get_future();
  ASSERT_EQ(server_done.wait_for(k_test_bound), std::future_status::ready);
  EXPECT_EQ(server_done.get(), "");

  std::lock_guard l(obs.m);
  std::vector<proto::message> expected{
      make_descriptor(1, server.session), proto::sync{2, 1, 0, {9, 9}}, proto::knots{3, 1, 0, 10, {1}},
      proto::knots{4, 1, 10, 20, {2}},    proto::knots{5, 1, 20, 30, {3}}, proto::skip{6, 8, proto::skip_reason::expired},
      proto::knots{8, 1, 50, 60, {4}},    proto::end{9, proto::end_reason::source_ended, 60, 0, 4, 4}};
  ASSERT_EQ(obs.records.size(), expected.size());
  for (std::size_t i = 0; i < expected.size(); ++i) EXPECT_TRUE(obs.records[i].body == expected[i]) << i;
  EXPECT_EQ(obs.records[4].flags, proto::k_flag_resent);
  const auto c = client.counters();
  EXPECT_EQ(c.connects, 2u);
  EXPECT_EQ(c.resumes, 1u);
  EXPECT_EQ(c.heartbeats_answered, 1u);
  EXPECT_EQ(c.last_seq, 9u);
  bool waited = false;
  for (const auto& [s, why] : obs.states) waited |= s == connection_state::waiting;
  EXPECT_TRUE(waited);
}

TEST(Connection, WrongTokenIsFatalAndNotRetried) {
  asio::io_context ioc;
  fake_server server(ioc);
  server.token = "right";
  std::atomic<int> accepted{0};
  asio::co_spawn(ioc, [&]() -> awaitable<void> {
    for (;;) {
      auto p = co_await server.accept();
      if (!p) co_return;
      ++accepted;
      (void)co_await server.handshake(*p);
      (void)co_await p->next(1000ms);
    }
  }, asio::detached);
  observer obs;
  auto opts = options_for(server);
  opts.token = "wrong";
  connection client(ioc.get_executor(), opts, obs.handler());
  io_runner io(ioc);
  client.start();
  auto stopped = obs.stopped.get_future();
  ASSERT_EQ(stopped.wait_for(k_test_bound), std::future_status::ready);
  EXPECT_NE(stopped.get().find("bad proof"), std::string::npos);
  EXPECT_EQ(accepted.load(), 1);
  EXPECT_EQ(client.counters().connects, 0u);
}

TEST(Connection, TokenRequiredButNoneConfiguredIsFatal) {
  asio::io_context ioc;
  fake_server server(ioc);
  server.token = "needed";
  asio::co_spawn(ioc, [&]() -> awaitable<void> {
    auto p = co_await server.accept();
    if (p) (void)co_await server.handshake(*p);
  }, asio::detached);
  observer obs;
  connection client(ioc.get_executor(), options_for(server), obs.handler());
  io_runner io(ioc);
  client.start();
  auto stopped = obs.stopped.get_future();
  ASSERT_EQ(stopped.wait_for(k_test_bound), std::future_status::ready);
  EXPECT_NE(stopped.get().find("requires a token"), std::string::npos);
}

TEST(Connection, NewSessionAfterReconnectSubscribesAfresh) {
  asio::io_context ioc;
  fake_server server(ioc);
  std::promise<std::string> server_result;
  asio::co_spawn(ioc, [&]() -> awaitable<void> {
    std::string problem;
    {
      auto p = co_await server.accept();
      (void)co_await server.handshake(*p);
      if (!(co_await p->expect<proto::subscribe>())) problem += "subscribe1;";
      {  // named: GCC 12 mis-destroys temporaries inside co_await expressions
        const proto::message msg = make_descriptor(100, server.session);
        co_await p->send(msg);
      }
      {  // named: GCC 12 mis-destroys temporaries inside co_await expressions
        const proto::message msg = proto::knots{101, 1, 0, 5, {}};
        co_await p->send(msg);
      }
      p->socket.close();
    }
    server.session = make_session(8);  // the daemon restarted: a new session
    {
      auto p = co_await server.accept();
      (void)co_await server.handshake(*p);
      if (!(co_await p->expect<proto::subscribe>())) problem += "subscribe2;";
      {  // named: GCC 12 mis-destroys temporaries inside co_await expressions
        const proto::message msg = make_descriptor(1, server.session);
        co_await p->send(msg);
      }
      {  // named: GCC 12 mis-destroys temporaries inside co_await expressions
        const proto::message msg = proto::end{2, proto::end_reason::shutdown, 0, 0, 0, 0};
        co_await p->send(msg);
      }
      (void)co_await p->next(2000ms);
    }
    server_result.set_value(problem);
  }, asio::detached);
  observer obs;
  connection client(ioc.get_executor(), options_for(server), obs.handler());
  io_runner io(ioc);
  client.start();
  auto stopped = obs.stopped.get_future();
  ASSERT_EQ(stopped.wait_for(k_test_bound), std::future_status::ready);
  auto done = server_result.get_future();
  ASSERT_EQ(done.wait_for(k_test_bound), std::future_status::ready);
  EXPECT_EQ(done.get(), "");
  std::lock_guard l(obs.m);
  EXPECT_EQ(obs.records.size(), 4u);
}

TEST(Connection, SilentServerAndMalformedDataLeadToResume) {
  asio::io_context ioc;
  fake_server server(ioc);
  std::promise<std::string> server_result;
  asio::co_spawn(ioc, [&]() -> awaitable<void> {
    std::string problem;
    {  // Sends a descriptor, then nothing: the client's idle timeout must reconnect.
      auto p = co_await server.accept();
      (void)co_await server.handshake(*p);
      (void)co_await p->expect<proto::subscribe>();
      {  // named: GCC 12 mis-destroys temporaries inside co_await expressions
        const proto::message msg = make_descriptor(1, server.session);
        co_await p->send(msg);
      }
      (void)co_await p->next(10000ms);  // returns when the client gives up
    }
    {  // Sends a corrupted record: the client must drop the connection and resume.
      auto p = co_await server.accept();
      (void)co_await server.handshake(*p);
      auto res = co_await p->expect<proto::resume>();
      if (!res || res->last_seq != 1) problem += "resume1;";
      const proto::message m2 = proto::knots{2, 1, 0, 1, {1}};
      auto bad = *proto::encode_record(m2);
      bad[10] ^= 0xFF;
      co_await p->send(std::move(bad));
      (void)co_await p->next(10000ms);
    }
    {
      auto p = co_await server.accept();
      (void)co_await server.handshake(*p);
      auto res = co_await p->expect<proto::resume>();
      if (!res || res->last_seq != 1) problem += "resume2;";
      const proto::message m2 = proto::knots{2, 1, 0, 1, {1}};
      co_await p->send(m2);
      {  // named: GCC 12 mis-destroys temporaries inside co_await expressions
        const proto::message msg = proto::end{3, proto::end_reason::shutdown, 0, 0, 1, 1};
        co_await p->send(msg);
      }
      (void)co_await p->next(2000ms);
    }
    server_result.set_value(problem);
  }, asio::detached);
  observer obs;
  auto opts = options_for(server);
  opts.idle_timeout = 300ms;
  connection client(ioc.get_executor(), opts, obs.handler());
  io_runner io(ioc);
  client.start();
  auto stopped = obs.stopped.get_future();
  ASSERT_EQ(stopped.wait_for(k_test_bound), std::future_status::ready);
  EXPECT_EQ(stopped.get(), "session ended");
  auto done = server_result.get_future();
  ASSERT_EQ(done.wait_for(k_test_bound), std::future_status::ready);
  EXPECT_EQ(done.get(), "");
  std::lock_guard l(obs.m);
  ASSERT_EQ(obs.records.size(), 3u);
  EXPECT_EQ(client.counters().connects, 3u);
  EXPECT_EQ(client.counters().resumes, 2u);
}

TEST(Connection, StopWhileWaitingToReconnect) {
  asio::io_context ioc;
  // Nothing listens on this port: bind and close to get a free one.
  std::uint16_t port = 0;
  {
    tcp::acceptor a(ioc, tcp::endpoint(asio::ip::make_address("127.0.0.1"), 0));
    port = a.local_endpoint().port();
  }
  observer obs;
  client_options opts;
  opts.port = port;
  opts.backoff_initial = 20ms;
  opts.backoff_max = 40ms;
  opts.initial_attempts = 0;  // retry without bound
  connection client(ioc.get_executor(), opts, obs.handler());
  io_runner io(ioc);
  client.start();
  // At least one failed attempt, then stop.
  ASSERT_TRUE(knotstream::test::wait_until(
      [&] {
        std::lock_guard l(obs.m);
        for (const auto& [s, why] : obs.states)
          if (s == connection_state::waiting) return true;
        return false;
      },
      k_test_bound, "a failed attempt (state waiting)"));
  client.stop();
  auto stopped = obs.stopped.get_future();
  ASSERT_EQ(stopped.wait_for(k_test_bound), std::future_status::ready);
  EXPECT_EQ(stopped.get(), "stopped");
}

std::uint16_t closed_port(asio::io_context& ioc) {
  // Nothing listens on this port: bind and close to get a free one.
  tcp::acceptor a(ioc, tcp::endpoint(asio::ip::make_address("127.0.0.1"), 0));
  return a.local_endpoint().port();
}

std::size_t count_states(observer& obs, connection_state which) {
  std::lock_guard l(obs.m);
  std::size_t n = 0;
  for (const auto& [s, why] : obs.states) n += s == which ? 1 : 0;
  return n;
}

TEST(Connection, AServerThatCannotBeReachedAtFirstIsGivenUpAfterTheInitialAttempts) {
  asio::io_context ioc;
  observer obs;
  client_options opts;
  opts.port = closed_port(ioc);
  opts.backoff_initial = 10ms;
  opts.backoff_max = 20ms;
  opts.initial_attempts = 3;
  connection client(ioc.get_executor(), opts, obs.handler());
  io_runner io(ioc);
  client.start();
  auto stopped = obs.stopped.get_future();
  ASSERT_EQ(stopped.wait_for(k_test_bound), std::future_status::ready);
  const auto why = stopped.get();
  EXPECT_NE(why.find("connect failed"), std::string::npos) << why;
  EXPECT_NE(why.find("gave up after 3 attempts"), std::string::npos) << why;
  EXPECT_EQ(count_states(obs, connection_state::connecting), 3u);
}

// The peer of each case: accept, then say nothing, or something that is not knotstream.
void not_knotstream_peer(asio::io_context& ioc, fake_server& server, std::atomic<int>& accepted, std::string reply) {
  asio::co_spawn(ioc, [&server, &accepted, reply]() -> awaitable<void> {
    for (;;) {
      auto p = co_await server.accept();
      if (!p) co_return;
      ++accepted;
      if (!reply.empty()) co_await p->send(std::vector<std::uint8_t>(reply.begin(), reply.end()));
      (void)co_await p->next(5000ms);  // until the client closes
    }
  }, asio::detached);
}

TEST(Connection, APeerThatSendsNoChallengeOrNotKnotstreamIsNotRetried) {
  for (const std::string& reply : {std::string(), std::string("HTTP/1.1 400 Bad Request\r\n\r\n")}) {
    SCOPED_TRACE(reply.empty() ? "silent" : "HTTP");
    asio::io_context ioc;
    fake_server server(ioc);
    std::atomic<int> accepted{0};
    not_knotstream_peer(ioc, server, accepted, reply);
    observer obs;
    auto opts = options_for(server);
    opts.handshake_timeout = 200ms;
    connection client(ioc.get_executor(), opts, obs.handler());
    io_runner io(ioc);
    client.start();
    auto stopped = obs.stopped.get_future();
    ASSERT_EQ(stopped.wait_for(k_test_bound), std::future_status::ready);
    const auto why = stopped.get();
    EXPECT_NE(why.find("no knotstream server at 127.0.0.1:" + std::to_string(server.port())), std::string::npos) << why;
    EXPECT_NE(why.find(reply.empty() ? "timed out after 200 ms" : "malformed"), std::string::npos) << why;
    EXPECT_EQ(accepted.load(), 1);
    EXPECT_EQ(client.counters().connects, 0u);
  }
}

TEST(Connection, ARefusedSubscriptionEndsTheConnectionWithTheServersMessage) {
  asio::io_context ioc;
  fake_server server(ioc);
  std::atomic<int> accepted{0};
  asio::co_spawn(ioc, [&]() -> awaitable<void> {
    for (;;) {
      auto p = co_await server.accept();
      if (!p) co_return;
      ++accepted;
      (void)co_await server.handshake(*p);
      (void)co_await p->expect<proto::subscribe>();
      {  // named: GCC 12 mis-destroys temporaries inside co_await expressions
        const proto::message msg =
            proto::error_record{std::uint16_t(proto::error_code::bad_subscription), "no channel matches the subscription"};
        co_await p->send(msg);
      }
      (void)co_await p->next(2000ms);
    }
  }, asio::detached);
  observer obs;
  auto opts = options_for(server);
  opts.channels = {"NOPE"};
  connection client(ioc.get_executor(), opts, obs.handler());
  io_runner io(ioc);
  client.start();
  auto stopped = obs.stopped.get_future();
  ASSERT_EQ(stopped.wait_for(k_test_bound), std::future_status::ready);
  EXPECT_NE(stopped.get().find("no channel matches the subscription"), std::string::npos);
  EXPECT_EQ(accepted.load(), 1);
}

// Once a session was running, a server that goes away is retried without bound: more failed
// attempts than the initial ones allow, until stop().
TEST(Connection, ASessionThatWasRunningIsRetriedBeyondTheInitialAttempts) {
  asio::io_context ioc;
  auto server = std::make_unique<fake_server>(ioc);
  std::promise<void> served;
  asio::co_spawn(ioc, [&]() -> awaitable<void> {
    auto p = co_await server->accept();
    (void)co_await server->handshake(*p);
    (void)co_await p->expect<proto::subscribe>();
    {  // named: GCC 12 mis-destroys temporaries inside co_await expressions
      const proto::message msg = make_descriptor(1, server->session);
      co_await p->send(msg);
    }
    p->socket.close();
    server->acceptor.close();  // the server is gone: every later attempt is refused
    served.set_value();
  }, asio::detached);
  observer obs;
  auto opts = options_for(*server);
  opts.initial_attempts = 1;
  connection client(ioc.get_executor(), opts, obs.handler());
  io_runner io(ioc);
  client.start();
  ASSERT_EQ(served.get_future().wait_for(k_test_bound), std::future_status::ready);
  ASSERT_TRUE(knotstream::test::wait_until([&] { return count_states(obs, connection_state::waiting) >= 4; },
                                           k_test_bound, "four failed reconnection attempts"));
  EXPECT_FALSE(obs.done.load());
  client.stop();
  auto stopped = obs.stopped.get_future();
  ASSERT_EQ(stopped.wait_for(k_test_bound), std::future_status::ready);
  EXPECT_EQ(stopped.get(), "stopped");
  EXPECT_EQ(client.counters().connects, 1u);
}

TEST(Auth, HmacSha256MatchesRfc4231) {
  // RFC 4231 test case 2: key "Jefe", data "what do ya want for nothing?".
  const std::string key = "Jefe", data = "what do ya want for nothing?";
  const auto mac = hmac_sha256({reinterpret_cast<const std::uint8_t*>(key.data()), key.size()},
                               {reinterpret_cast<const std::uint8_t*>(data.data()), data.size()});
  const std::array<std::uint8_t, 32> expected{0x5b, 0xdc, 0xc1, 0x46, 0xbf, 0x60, 0x75, 0x4e, 0x6a, 0x04, 0x24,
                                              0x26, 0x08, 0x95, 0x75, 0xc7, 0x5a, 0x00, 0x3f, 0x08, 0x9d, 0x27,
                                              0x39, 0x83, 0x9d, 0xec, 0x58, 0xb9, 0x64, 0xec, 0x38, 0x43};
  EXPECT_EQ(mac, expected);
  EXPECT_NE(random_nonce(), random_nonce());
}

}  // namespace
}  // namespace knotstream::client
