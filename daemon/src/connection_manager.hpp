#pragma once
// connection_manager: who is connected. Adds and forgets connections, wakes them when records
// arrive, sweeps them for timeouts (handshake, stall, closing grace) and heartbeats, and at
// shutdown tells whether they have drained and then stops them all. io_context thread only.
#include <chrono>
#include <cstdint>
#include <map>
#include <memory>
#include <string>

#include "connection.hpp"
#include "knotstream/daemon/peer_address.hpp"

namespace knotstream::daemon {

class connection_manager {
 public:
  using clock_type = std::chrono::steady_clock;

  [[nodiscard]] std::uint64_t next_id() noexcept { return next_id_++; }
  void add(std::shared_ptr<connection> c);
  void remove(std::uint64_t id);
  [[nodiscard]] std::size_t size() const noexcept { return clients_.size(); }
  [[nodiscard]] const std::map<std::uint64_t, std::shared_ptr<connection>>& all() const noexcept { return clients_; }
  /// The connection `id`, or nullptr.
  [[nodiscard]] std::shared_ptr<connection> find(std::uint64_t id) const;
  /// The connections before their HELLO, oldest first (ids are given in order of arrival).
  [[nodiscard]] std::vector<handshaking_peer> before_hello() const;
  /// How many are past their HELLO (delivery.max_clients counts these).
  [[nodiscard]] std::size_t past_hello() const;

  /// New records: every waiting subscriber writes them now or wakes its writer.
  void records_arrived();
  /// Timeouts and heartbeats. `dropped_slow` counts stall disconnects.
  void sweep(clock_type::time_point now, const delivery_config& d, spdlog::logger& log, std::uint64_t& dropped_slow);
  /// True when no subscriber is still owed anything.
  [[nodiscard]] bool drained() const;
  /// Shutdown: ERROR shutting_down to each client (a subscriber still writing is closed).
  void stop_all();
  /// Close every connection now.
  void close_all(const std::string& why);
  /// The server is destroyed: abandon every connection (no logs, no callbacks) and forget them.
  void abandon_all();

 private:
  std::map<std::uint64_t, std::shared_ptr<connection>> clients_;
  std::uint64_t next_id_ = 1;
};

}  // namespace knotstream::daemon
