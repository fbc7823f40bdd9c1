#pragma once
// The server shell's small shared vocabulary: Asio names, the clocks, binding a listener.
#include <boost/asio/as_tuple.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/use_awaitable.hpp>

#include <chrono>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

namespace knotstream::daemon::net {

namespace asio = boost::asio;
using tcp = asio::ip::tcp;
using clock_type = std::chrono::steady_clock;
inline constexpr auto use_tuple = asio::as_tuple(asio::use_awaitable);

/// The steady clock in nanoseconds (PONG, WELCOME, frame host stamps).
std::int64_t mono_ns();
/// The UTC clock in nanoseconds.
std::int64_t utc_ns();
/// Lower-case hex of `b`.
std::string hex(std::span<const std::uint8_t> b);

/// The address's bytes in network order: 4 (IPv4) or 16 (IPv6), for peer_address.hpp's policy.
std::vector<std::uint8_t> address_bytes(const asio::ip::address& a);

/// Open, bind and listen `a` on address:port. Throws std::runtime_error naming `what` (the config
/// key) and the address when the address is not one or cannot be bound.
void listen_on(tcp::acceptor& a, const std::string& address, std::uint16_t port, const char* what);

}  // namespace knotstream::daemon::net
