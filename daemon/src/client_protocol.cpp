#include "knotstream/daemon/client_protocol.hpp"

#include "knotstream/daemon/glob.hpp"
#include "knotstream/protocol/auth.hpp"
#include "knotstream/protocol/encoder.hpp"
#include "knotstream/protocol/handshake.hpp"

namespace knotstream::daemon {

const char* role_name(protocol::role r) noexcept {
  switch (r) {
    case protocol::role::viewer: return "viewer";
    case protocol::role::recorder: return "recorder";
    case protocol::role::control: return "control";
  }
  return "?";
}

client_protocol::client_protocol(const protocol::session_id& session, const protocol::nonce& server_nonce,
                                 std::span<const std::uint8_t> token)
    : token_(token.begin(), token.end()) {
  challenge_.min_version = 1;
  challenge_.max_version = protocol::k_protocol_version;
  challenge_.session = session;
  challenge_.server_nonce = server_nonce;
  challenge_.auth_required = !token_.empty();
  challenge_.server_name = "knotstreamd";
}

std::vector<std::uint8_t> client_protocol::greeting() const {
  std::vector<std::uint8_t> out;
  protocol::encode_preamble(out);
  (void)protocol::encode(challenge_, out);
  return out;
}

void client_protocol::fail(protocol::error_code code, std::string message, std::vector<client_action>& out, bool warn) {
  phase_ = client_phase::ended;
  out.emplace_back(fail_client{code, std::move(message), warn});
}

std::vector<client_action> client_protocol::on_malformed(const error& f) {
  std::vector<client_action> out;
  if (phase_ == client_phase::ended) return out;
  const bool preamble = f.offset != error::k_no_offset && f.offset < protocol::k_preamble_size;
  fail(preamble ? protocol::error_code::unsupported_version : protocol::error_code::malformed,
       "malformed input: " + f.describe(), out);
  return out;
}

std::vector<client_action> client_protocol::on_record(const protocol::record& rec, const client_facts& facts) {
  using namespace protocol;
  std::vector<client_action> out;
  if (phase_ == client_phase::ended) return out;
  const auto& m = rec.body;
  if (const auto* e = std::get_if<error_record>(&m)) {
    phase_ = client_phase::ended;
    out.emplace_back(close_client{"the client sent ERROR " + std::to_string(e->code) + ": " + e->message});
    return out;
  }
  if (phase_ == client_phase::handshake) {
    if (const auto* h = std::get_if<hello>(&m)) on_hello(*h, facts, out);
    else fail(error_code::unexpected_record, std::string("expected HELLO, got ") + to_string(type_of(m)), out);
    return out;
  }
  if (const auto* p = std::get_if<ping>(&m)) {
    out.emplace_back(send_message{pong{p->id, p->origin_ns, facts.monotonic_ns, facts.monotonic_ns}});
    return out;
  }
  if (const auto* h = std::get_if<heartbeat>(&m)) {
    if (!h->reply) out.emplace_back(send_message{heartbeat{h->counter, true}});
    return out;
  }
  if (std::holds_alternative<stats_request>(m)) {
    out.emplace_back(send_stats{});
    return out;
  }
  if (std::holds_alternative<unknown_record>(m)) return out;  // skipped by length (spec §3.4)
  if (std::holds_alternative<sync_request>(m)) {
    // Cheap to honour (no record is made for it), but bounded all the same: a flood is counted.
    const bool limited =
        last_sync_request_ns_ && facts.monotonic_ns - *last_sync_request_ns_ < k_sync_request_interval_ns;
    if (!limited) last_sync_request_ns_ = facts.monotonic_ns;
    out.emplace_back(request_sync{limited});
    return out;
  }
  if (phase_ == client_phase::welcomed) {
    if (const auto* s = std::get_if<subscribe>(&m)) {
      on_subscribe(s->delivery_class, s->patterns, nullptr, facts, out);
      return out;
    }
    if (const auto* r = std::get_if<resume>(&m)) {
      on_subscribe(r->delivery_class, r->patterns, r, facts, out);
      return out;
    }
  }
  fail(error_code::unexpected_record, std::string("unexpected ") + to_string(type_of(m)), out);
  return out;
}

void client_protocol::on_hello(const protocol::hello& h, const client_facts& facts, std::vector<client_action>& out) {
  using namespace protocol;
  name_ = h.client_name;
  role_ = h.client_role;
  auto v = negotiate_version(h.min_version, h.max_version, challenge_.min_version, challenge_.max_version);
  if (!v) {
    fail(error_code::unsupported_version, "no common protocol version (client " + std::to_string(h.min_version) + "-" +
                                              std::to_string(h.max_version) + ", server 1-" +
                                              std::to_string(k_protocol_version) + ")",
         out);
    return;
  }
  welcome w;
  w.version = *v;
  w.capabilities = h.capabilities & k_cap_all;
  w.session = challenge_.session;
  w.descriptor_epoch = facts.session_started ? 1 : 0;
  w.server_monotonic_ns = facts.monotonic_ns;
  w.server_utc_ns = facts.utc_ns;
  if (!token_.empty()) {
    if (!client_proof_valid(h.proof, token_, challenge_.server_nonce, h.client_nonce, challenge_.session, h.client_role,
                            h.client_name)) {
      fail(error_code::auth_failed, h.proof.empty() ? "authentication required: no proof" : "authentication failed: wrong proof", out);
      return;
    }
    w.proof = server_proof(token_, challenge_.server_nonce, h.client_nonce, challenge_.session, h.client_role);
  }
  // The limit counts clients past their handshake, checked once this one has proved itself:
  // connections that never send a HELLO have their own budget (listen.max_handshaking).
  if (facts.client_limit_reached) {
    fail(error_code::too_many_clients, "the client limit (" + std::to_string(facts.max_clients) + ") is reached", out);
    return;
  }
  out.emplace_back(send_message{std::move(w)});
  phase_ = client_phase::welcomed;
  out.emplace_back(log_info{std::string("welcome, role ") + role_name(role_)});
}

void client_protocol::on_subscribe(protocol::delivery cls, const std::vector<std::string>& patterns,
                                   const protocol::resume* r, const client_facts& facts, std::vector<client_action>& out) {
  using namespace protocol;
  if (cls == delivery::record && role_ == role::viewer) {
    fail(error_code::forbidden, "role viewer may not subscribe as record (use live, or role recorder)", out);
    return;
  }
  if (!patterns.empty() && facts.labels != nullptr && !any_label_matches(patterns, *facts.labels)) {
    fail(error_code::bad_subscription, "no channel matches the subscription", out);
    return;
  }
  const auto dc = cls == delivery::record ? delivery_class::record : delivery_class::live;
  const char* cls_name = cls == delivery::record ? "record" : "live";
  if (r != nullptr && r->session == challenge_.session) {
    if (r->last_seq >= facts.next_seq && facts.next_seq != 0) {
      fail(error_code::bad_subscription, "RESUME after seq " + std::to_string(r->last_seq) + ", which this session never sent", out);
      return;
    }
    if (facts.session_ended && r->last_seq + 1 == facts.next_seq) {
      // It has the END already: nothing will ever follow. Say so rather than leave it waiting.
      fail(error_code::bad_subscription,
           "RESUME after seq " + std::to_string(r->last_seq) + ": that was the END, the session is over", out, false);
      return;
    }
    out.emplace_back(start_delivery{dc, r->last_seq});
    out.emplace_back(log_info{"resume after seq " + std::to_string(r->last_seq) + " as " + cls_name});
  } else {
    out.emplace_back(start_delivery{dc, std::nullopt});
    out.emplace_back(log_info{std::string("subscribe as ") + cls_name + (r != nullptr ? " (resume of another session)" : "")});
  }
  phase_ = client_phase::subscribed;
}

}  // namespace knotstream::daemon
