// The client-protocol state machine without sockets: each record a client sends, with the facts
// the server would pass, and the actions that come back.
#include "knotstream/daemon/client_protocol.hpp"

#include <gtest/gtest.h>

#include "knotstream/protocol/auth.hpp"
#include "knotstream/protocol/record_decoder.hpp"

namespace knotstream::daemon {
namespace {

namespace proto = protocol;

const proto::session_id k_session{1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16};
const proto::nonce k_server_nonce{42, 43, 44};
const std::vector<std::uint8_t> k_token{'s', 'e', 'c', 'r', 'e', 't'};

proto::record rec(proto::message m) { return proto::record{0, std::move(m)}; }

client_facts facts_now() {
  client_facts f;
  f.monotonic_ns = 1'000'000;
  f.utc_ns = 1'700'000'000'000'000'000;
  f.next_seq = 20;
  return f;
}

proto::hello hello_as(proto::role r, std::string name = "test") {
  proto::hello h;
  h.capabilities = 0xFFFF'FFFF;
  h.client_role = r;
  h.client_name = std::move(name);
  h.client_nonce = proto::nonce{7, 7, 7};
  return h;
}

template <class T>
const T& only(const std::vector<client_action>& a) {
  EXPECT_EQ(a.size(), 1u);
  EXPECT_TRUE(!a.empty() && std::holds_alternative<T>(a.front()));
  return std::get<T>(a.front());
}

// The actions' fail_client, checked for code and message; the machine has ended.
void expect_failure(const client_protocol& p, const std::vector<client_action>& a, proto::error_code code,
                    const std::string& message) {
  const auto& f = only<fail_client>(a);
  EXPECT_EQ(f.code, code);
  EXPECT_EQ(f.message, message);
  EXPECT_EQ(p.phase(), client_phase::ended);
}

// A client that has been welcomed (no token) with this role.
client_protocol welcomed(proto::role r) {
  client_protocol p(k_session, k_server_nonce, {});
  (void)p.on_record(rec(hello_as(r)), facts_now());
  EXPECT_EQ(p.phase(), client_phase::welcomed);
  return p;
}

TEST(ClientProtocol, GreetingIsThePreambleAndTheChallenge) {
  for (const bool with_token : {false, true}) {
    client_protocol p(k_session, k_server_nonce, with_token ? std::span<const std::uint8_t>(k_token) : std::span<const std::uint8_t>());
    proto::record_decoder d;
    std::vector<proto::record> out;
    const auto bytes = p.greeting();
    const auto r = d.feed(bytes, out);
    ASSERT_NE(r.status, proto::decode_status::error);
    ASSERT_EQ(out.size(), 1u);
    const auto& c = std::get<proto::challenge>(out[0].body);
    EXPECT_EQ(c, p.challenge());
    EXPECT_EQ(c.session, k_session);
    EXPECT_EQ(c.server_nonce, k_server_nonce);
    EXPECT_EQ(c.auth_required, with_token);
    EXPECT_EQ(c.min_version, 1);
    EXPECT_EQ(c.max_version, proto::k_protocol_version);
    EXPECT_EQ(c.server_name, "knotstreamd");
  }
}

TEST(ClientProtocol, TheWelcomeNamesTheHighestVersionBothSpeak) {
  for (const std::uint16_t offer : {1, 2, 7}) {
    client_protocol p(k_session, k_server_nonce, {});
    auto h = hello_as(proto::role::recorder, "rec");
    h.max_version = offer;
    const auto a = p.on_record(rec(h), facts_now());
    ASSERT_FALSE(a.empty());
    const auto& w = std::get<proto::welcome>(std::get<send_message>(a[0]).message);
    EXPECT_EQ(w.version, std::min<std::uint16_t>(offer, proto::k_protocol_version)) << offer;
  }
}

TEST(ClientProtocol, HelloWithoutTokenIsWelcomedWithTheServersFacts) {
  client_protocol p(k_session, k_server_nonce, {});
  auto f = facts_now();
  f.session_started = true;
  const auto a = p.on_record(rec(hello_as(proto::role::recorder, "rec-1")), f);
  ASSERT_EQ(a.size(), 2u);
  const auto& w = std::get<proto::welcome>(std::get<send_message>(a[0]).message);
  EXPECT_EQ(w.version, 1);  // the HELLO offers 1-1 (a knotstream 0.1 client): version 1 it is
  EXPECT_EQ(w.capabilities, proto::k_cap_all);  // only what the server knows
  EXPECT_EQ(w.session, k_session);
  EXPECT_EQ(w.descriptor_epoch, 1u);
  EXPECT_EQ(w.server_monotonic_ns, f.monotonic_ns);
  EXPECT_EQ(w.server_utc_ns, f.utc_ns);
  EXPECT_TRUE(w.proof.empty());
  EXPECT_EQ(std::get<log_info>(a[1]).text, "welcome, role recorder");
  EXPECT_EQ(p.phase(), client_phase::welcomed);
  EXPECT_EQ(p.name(), "rec-1");
  EXPECT_EQ(p.role(), proto::role::recorder);

  client_protocol q(k_session, k_server_nonce, {});
  const auto b = q.on_record(rec(hello_as(proto::role::viewer)), facts_now());
  EXPECT_EQ(std::get<proto::welcome>(std::get<send_message>(b[0]).message).descriptor_epoch, 0u);  // no session yet
}

TEST(ClientProtocol, AnythingButHelloFirstFailsAndEndsTheClient) {
  client_protocol p(k_session, k_server_nonce, {});
  expect_failure(p, p.on_record(rec(proto::subscribe{}), facts_now()), proto::error_code::unexpected_record,
                 "expected HELLO, got SUBSCRIBE");
  EXPECT_TRUE(p.on_record(rec(hello_as(proto::role::viewer)), facts_now()).empty());  // ended: nothing more

  client_protocol q(k_session, k_server_nonce, {});
  expect_failure(q, q.on_record(rec(proto::ping{1, 2}), facts_now()), proto::error_code::unexpected_record,
                 "expected HELLO, got PING");
}

TEST(ClientProtocol, NoCommonVersionIsUnsupported) {
  client_protocol p(k_session, k_server_nonce, {});
  auto h = hello_as(proto::role::viewer);
  h.min_version = 5;
  h.max_version = 6;
  expect_failure(p, p.on_record(rec(h), facts_now()), proto::error_code::unsupported_version,
                 "no common protocol version (client 5-6, server 1-" + std::to_string(proto::k_protocol_version) + ")");
  EXPECT_EQ(p.name(), "test");  // named in the failure's log line
}

TEST(ClientProtocol, TokenNeedsTheRightProofAndTheServerProvesItselfBack) {
  {
    client_protocol p(k_session, k_server_nonce, k_token);
    expect_failure(p, p.on_record(rec(hello_as(proto::role::recorder)), facts_now()), proto::error_code::auth_failed,
                   "authentication required: no proof");
  }
  {
    client_protocol p(k_session, k_server_nonce, k_token);
    auto h = hello_as(proto::role::recorder);
    const std::vector<std::uint8_t> other{'n', 'o', 'p', 'e'};
    h.proof = proto::client_proof(other, k_server_nonce, h.client_nonce, k_session, h.client_role, h.client_name);
    expect_failure(p, p.on_record(rec(h), facts_now()), proto::error_code::auth_failed, "authentication failed: wrong proof");
  }
  {
    // A proof for another role than the HELLO claims is wrong too.
    client_protocol p(k_session, k_server_nonce, k_token);
    auto h = hello_as(proto::role::control);
    h.proof = proto::client_proof(k_token, k_server_nonce, h.client_nonce, k_session, proto::role::viewer, h.client_name);
    expect_failure(p, p.on_record(rec(h), facts_now()), proto::error_code::auth_failed, "authentication failed: wrong proof");
  }
  client_protocol p(k_session, k_server_nonce, k_token);
  auto h = hello_as(proto::role::recorder);
  h.proof = proto::client_proof(k_token, k_server_nonce, h.client_nonce, k_session, h.client_role, h.client_name);
  const auto a = p.on_record(rec(h), facts_now());
  ASSERT_FALSE(a.empty());
  const auto& w = std::get<proto::welcome>(std::get<send_message>(a[0]).message);
  EXPECT_EQ(w.proof, proto::server_proof(k_token, k_server_nonce, h.client_nonce, k_session, h.client_role));
  EXPECT_EQ(w.proof.size(), proto::k_proof_size);
  EXPECT_EQ(p.phase(), client_phase::welcomed);
}

// The client limit counts clients past their HELLO, so it is checked at the HELLO, after the
// proof: an unproven client learns nothing but that its proof is wrong.
TEST(ClientProtocol, AHelloAtTheClientLimitIsRefused) {
  auto full = facts_now();
  full.client_limit_reached = true;
  full.max_clients = 64;
  {
    client_protocol p(k_session, k_server_nonce, {});
    expect_failure(p, p.on_record(rec(hello_as(proto::role::recorder)), full), proto::error_code::too_many_clients,
                   "the client limit (64) is reached");
  }
  {
    client_protocol p(k_session, k_server_nonce, k_token);
    expect_failure(p, p.on_record(rec(hello_as(proto::role::recorder)), full), proto::error_code::auth_failed,
                   "authentication required: no proof");
  }
  client_protocol p(k_session, k_server_nonce, {});
  (void)p.on_record(rec(hello_as(proto::role::recorder)), facts_now());
  EXPECT_EQ(p.phase(), client_phase::welcomed);
}

TEST(ClientProtocol, SubscribeChecksRoleAndPatterns) {
  {
    auto p = welcomed(proto::role::viewer);
    expect_failure(p, p.on_record(rec(proto::subscribe{proto::delivery::record, {}}), facts_now()), proto::error_code::forbidden,
                   "role viewer may not subscribe as record (use live, or role recorder)");
  }
  const std::vector<std::string> labels{"LASI", "RASI", "LKNE"};
  {
    auto p = welcomed(proto::role::recorder);
    auto f = facts_now();
    f.labels = &labels;
    expect_failure(p, p.on_record(rec(proto::subscribe{proto::delivery::record, {"*HEAD*"}}), f),
                   proto::error_code::bad_subscription, "no channel matches the subscription");
  }
  {
    auto p = welcomed(proto::role::viewer);
    auto f = facts_now();
    f.labels = &labels;
    const auto a = p.on_record(rec(proto::subscribe{proto::delivery::live, {"?ASI"}}), f);
    ASSERT_EQ(a.size(), 2u);
    const auto& d = std::get<start_delivery>(a[0]);
    EXPECT_EQ(d.cls, delivery_class::live);
    EXPECT_FALSE(d.resume_after);
    EXPECT_EQ(std::get<log_info>(a[1]).text, "subscribe as live");
    EXPECT_EQ(p.phase(), client_phase::subscribed);
  }
  {
    // Before the session has labels, any pattern is taken.
    auto p = welcomed(proto::role::recorder);
    const auto a = p.on_record(rec(proto::subscribe{proto::delivery::record, {"*HEAD*"}}), facts_now());
    EXPECT_EQ(std::get<start_delivery>(a.at(0)).cls, delivery_class::record);
  }
}

TEST(ClientProtocol, ResumeOfThisSessionContinuesAfterTheLastSeqItHas) {
  auto p = welcomed(proto::role::recorder);
  const auto a = p.on_record(rec(proto::resume{k_session, 5, proto::delivery::record, {}}), facts_now());
  ASSERT_EQ(a.size(), 2u);
  const auto& d = std::get<start_delivery>(a[0]);
  EXPECT_EQ(d.cls, delivery_class::record);
  EXPECT_EQ(d.resume_after, std::optional<std::uint64_t>(5));
  EXPECT_EQ(std::get<log_info>(a[1]).text, "resume after seq 5 as record");

  // Another session's RESUME joins this one afresh.
  auto q = welcomed(proto::role::recorder);
  proto::session_id other = k_session;
  other[0] ^= 0xFF;
  const auto b = q.on_record(rec(proto::resume{other, 5, proto::delivery::live, {}}), facts_now());
  ASSERT_EQ(b.size(), 2u);
  EXPECT_FALSE(std::get<start_delivery>(b[0]).resume_after);
  EXPECT_EQ(std::get<log_info>(b[1]).text, "subscribe as live (resume of another session)");
}

TEST(ClientProtocol, ResumeBeyondTheSessionOrAfterItsEndFails) {
  {
    auto p = welcomed(proto::role::recorder);
    auto f = facts_now();  // next_seq 20
    expect_failure(p, p.on_record(rec(proto::resume{k_session, 20, proto::delivery::record, {}}), f),
                   proto::error_code::bad_subscription, "RESUME after seq 20, which this session never sent");
  }
  {
    // A session that has numbered nothing yet takes any RESUME of its id.
    auto p = welcomed(proto::role::recorder);
    auto f = facts_now();
    f.next_seq = 0;
    const auto a = p.on_record(rec(proto::resume{k_session, 99, proto::delivery::record, {}}), f);
    EXPECT_EQ(std::get<start_delivery>(a.at(0)).resume_after, std::optional<std::uint64_t>(99));
  }
  {
    auto p = welcomed(proto::role::recorder);
    auto f = facts_now();
    f.session_ended = true;
    const auto a = p.on_record(rec(proto::resume{k_session, 19, proto::delivery::record, {}}), f);
    expect_failure(p, a, proto::error_code::bad_subscription, "RESUME after seq 19: that was the END, the session is over");
    EXPECT_FALSE(std::get<fail_client>(a[0]).warn);  // an orderly end, not a client's mistake
  }
  {
    // Ended, but the client has not got the END yet: it resumes.
    auto p = welcomed(proto::role::recorder);
    auto f = facts_now();
    f.session_ended = true;
    const auto a = p.on_record(rec(proto::resume{k_session, 18, proto::delivery::record, {}}), f);
    EXPECT_EQ(std::get<start_delivery>(a.at(0)).resume_after, std::optional<std::uint64_t>(18));
  }
}

TEST(ClientProtocol, ControlRecordsAreAnsweredAfterTheHello) {
  for (const bool subscribed : {false, true}) {
    auto p = welcomed(proto::role::recorder);
    if (subscribed) (void)p.on_record(rec(proto::subscribe{proto::delivery::record, {}}), facts_now());
    auto f = facts_now();
    const auto pinged = p.on_record(rec(proto::ping{9, 123}), f);
    const auto& pong = std::get<proto::pong>(only<send_message>(pinged).message);
    EXPECT_EQ(pong.id, 9u);
    EXPECT_EQ(pong.origin_ns, 123);
    EXPECT_EQ(pong.receive_ns, f.monotonic_ns);
    EXPECT_EQ(pong.transmit_ns, f.monotonic_ns);
    const auto beat = p.on_record(rec(proto::heartbeat{4, false}), f);
    const auto& hb = std::get<proto::heartbeat>(only<send_message>(beat).message);
    EXPECT_EQ(hb, (proto::heartbeat{4, true}));
    EXPECT_TRUE(p.on_record(rec(proto::heartbeat{5, true}), f).empty());  // a reply is not answered
    (void)only<send_stats>(p.on_record(rec(proto::stats_request{}), f));
    (void)only<request_sync>(p.on_record(rec(proto::sync_request{}), f));
    EXPECT_TRUE(p.on_record(rec(proto::unknown_record{0x7777, {1, 2}}), f).empty());  // skipped (spec §3.4)
    EXPECT_EQ(p.phase(), subscribed ? client_phase::subscribed : client_phase::welcomed);
  }
}

// SYNC_REQUESTs are honoured once per k_sync_request_interval_ns of the server's clock; the rest
// are reported as rate-limited (the shell counts them), never as an error.
TEST(ClientProtocol, SyncRequestsAreRateLimited) {
  auto p = welcomed(proto::role::viewer);
  (void)p.on_record(rec(proto::subscribe{proto::delivery::live, {}}), facts_now());
  auto f = facts_now();
  const auto request = [&](std::int64_t at_ns) {
    f.monotonic_ns = at_ns;
    return only<request_sync>(p.on_record(rec(proto::sync_request{}), f)).rate_limited;
  };
  const std::int64_t t0 = 5'000'000'000;
  EXPECT_FALSE(request(t0));
  EXPECT_TRUE(request(t0));
  EXPECT_TRUE(request(t0 + k_sync_request_interval_ns - 1));
  EXPECT_FALSE(request(t0 + k_sync_request_interval_ns));  // the interval from the last honoured one
  EXPECT_TRUE(request(t0 + k_sync_request_interval_ns + 1));
  EXPECT_FALSE(request(t0 + 5 * k_sync_request_interval_ns));
  EXPECT_EQ(p.phase(), client_phase::subscribed);
}

TEST(ClientProtocol, SecondSubscribeOrServerRecordIsUnexpected) {
  auto p = welcomed(proto::role::recorder);
  (void)p.on_record(rec(proto::subscribe{proto::delivery::record, {}}), facts_now());
  expect_failure(p, p.on_record(rec(proto::subscribe{proto::delivery::record, {}}), facts_now()),
                 proto::error_code::unexpected_record, "unexpected SUBSCRIBE");
  auto q = welcomed(proto::role::recorder);
  expect_failure(q, q.on_record(rec(proto::welcome{}), facts_now()), proto::error_code::unexpected_record, "unexpected WELCOME");
  auto r = welcomed(proto::role::recorder);
  expect_failure(r, r.on_record(rec(proto::hello{}), facts_now()), proto::error_code::unexpected_record, "unexpected HELLO");
}

TEST(ClientProtocol, ClientErrorClosesWithoutAnswer) {
  for (const bool after_hello : {false, true}) {
    client_protocol p(k_session, k_server_nonce, {});
    if (after_hello) (void)p.on_record(rec(hello_as(proto::role::viewer)), facts_now());
    proto::error_record e;
    e.code = 7;
    e.message = "bye";
    EXPECT_EQ(only<close_client>(p.on_record(rec(e), facts_now())).why, "the client sent ERROR 7: bye");
    EXPECT_EQ(p.phase(), client_phase::ended);
  }
}

TEST(ClientProtocol, MalformedInputNamesWhereAndABadPreambleIsAVersionError) {
  {
    client_protocol p(k_session, k_server_nonce, {});
    expect_failure(p, p.on_malformed(make_error("bad magic", 2)), proto::error_code::unsupported_version,
                   "malformed input: bad magic (at byte 2)");
  }
  {
    auto p = welcomed(proto::role::viewer);
    expect_failure(p, p.on_malformed(make_error("body too long", 40)), proto::error_code::malformed,
                   "malformed input: body too long (at byte 40)");
    EXPECT_TRUE(p.on_malformed(make_error("again", 50)).empty());
  }
  {
    client_protocol p(k_session, k_server_nonce, {});
    expect_failure(p, p.on_malformed(make_error("no offset")), proto::error_code::malformed, "malformed input: no offset");
  }
}

TEST(ClientProtocol, EndedByTheShellHandlesNothingMore) {
  auto p = welcomed(proto::role::viewer);
  p.end();
  EXPECT_EQ(p.phase(), client_phase::ended);
  EXPECT_TRUE(p.on_record(rec(proto::ping{1, 1}), facts_now()).empty());
}

TEST(ClientProtocol, RoleNames) {
  EXPECT_STREQ(role_name(proto::role::viewer), "viewer");
  EXPECT_STREQ(role_name(proto::role::recorder), "recorder");
  EXPECT_STREQ(role_name(proto::role::control), "control");
}

}  // namespace
}  // namespace knotstream::daemon
