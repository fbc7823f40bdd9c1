#include "connection_manager.hpp"

#include <vector>

namespace knotstream::daemon {
namespace {

constexpr auto k_heartbeat_interval = std::chrono::seconds(1);
constexpr auto k_closing_grace = std::chrono::seconds(2);

// A copy to iterate: closing a connection removes it from the map.
std::vector<std::shared_ptr<connection>> snapshot(const std::map<std::uint64_t, std::shared_ptr<connection>>& m) {
  std::vector<std::shared_ptr<connection>> all;
  all.reserve(m.size());
  for (const auto& [id, c] : m) all.push_back(c);
  return all;
}

}  // namespace

void connection_manager::add(std::shared_ptr<connection> c) {
  const auto id = c->id();
  clients_.emplace(id, std::move(c));
}

void connection_manager::remove(std::uint64_t id) { clients_.erase(id); }

std::shared_ptr<connection> connection_manager::find(std::uint64_t id) const {
  const auto it = clients_.find(id);
  return it == clients_.end() ? nullptr : it->second;
}

std::vector<handshaking_peer> connection_manager::before_hello() const {
  std::vector<handshaking_peer> out;
  for (const auto& [id, c] : clients_) {
    if (c->before_hello()) out.push_back({id, c->address()});
  }
  return out;
}

std::size_t connection_manager::past_hello() const {
  std::size_t n = 0;
  for (const auto& [id, c] : clients_) n += c->past_hello() ? 1 : 0;
  return n;
}

void connection_manager::records_arrived() {
  for (auto& [id, c] : clients_) c->records_arrived();
}

void connection_manager::sweep(clock_type::time_point now, const delivery_config& d, spdlog::logger& log,
                               std::uint64_t& dropped_slow) {
  for (auto& c : snapshot(clients_)) {
    if (c->closed()) continue;
    if (c->closing()) {
      if (now - c->closing_since() > k_closing_grace) c->close_now("it did not take its ERROR");
      continue;
    }
    if (c->in_handshake() && now - c->accepted_at() > d.handshake_timeout) {
      c->fail(protocol::error_code::timeout,
              "the handshake did not complete within " + std::to_string(d.handshake_timeout.count()) + " s");
      continue;
    }
    // Bytes the client has not acknowledged, not what the daemon could still hand to its kernel:
    // megabytes of socket buffer must not hide a client that reads nothing (stall_watch).
    c->watch_delivery(now);
    if (c->stalled(now, d.stall_timeout)) {
      dropped_slow += 1;
      log.warn("{}: acknowledged nothing for {} s (stall timeout): disconnected", c->who(), d.stall_timeout.count());
      c->close_now("stall timeout");
      continue;
    }
    if (c->subscribed() && !c->writing() && now - c->last_write() >= k_heartbeat_interval) c->heartbeat();
  }
}

bool connection_manager::drained() const {
  for (const auto& [id, c] : clients_) {
    if (c->subscribed() && !c->drained()) return false;
  }
  return true;
}

void connection_manager::stop_all() {
  for (auto& c : snapshot(clients_)) {
    if (c->subscribed() && c->writing()) c->close_now("shutdown (still writing)");
    else c->fail(protocol::error_code::shutting_down, "the server is stopping", false);
  }
}

void connection_manager::close_all(const std::string& why) {
  for (auto& c : snapshot(clients_)) c->close_now(why);
}

void connection_manager::abandon_all() {
  for (auto& c : snapshot(clients_)) c->abandon();
  clients_.clear();
}

}  // namespace knotstream::daemon
