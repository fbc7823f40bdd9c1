#pragma once
/// \file
/// peer_address: what the daemon's admission policy needs to know of a client's IP address, as
/// its bytes in network order (4 for IPv4, 16 for IPv6). An IPv6 listener on `::` sees IPv4 clients
/// as IPv4-mapped addresses (`::ffff:a.b.c.d`, RFC 4291 §2.5.5.2): they are the IPv4 address they
/// stand for, for the loopback rule and for per-address limits alike. And the budget of connections
/// that have not completed their handshake. Pure; never throws (but for std::bad_alloc).

#include <cstdint>
#include <optional>
#include <span>
#include <vector>

namespace knotstream::daemon {

/// The address itself: an IPv4-mapped IPv6 address as its last 4 bytes (the IPv4 address), any
/// other address as given.
[[nodiscard]] std::span<const std::uint8_t> unmapped(std::span<const std::uint8_t> address) noexcept;

/// True for a loopback address: IPv4 127.0.0.0/8, IPv6 ::1, and an IPv4-mapped IPv4 loopback
/// address. False for anything else, including a span of neither 4 nor 16 bytes.
[[nodiscard]] bool is_loopback(std::span<const std::uint8_t> address) noexcept;

/// A connection in its handshake: no HELLO accepted yet (it has proved nothing).
struct handshaking_peer {
  std::uint64_t id = 0;
  std::vector<std::uint8_t> address;  ///< its address, unmapped()
};

/// A new connection from `address` (unmapped()) arrives while `open` (oldest first) are in their
/// handshake: the id of the one to close to make room for it, or none when there is room. When
/// `max_per_address` of them are from that address, its oldest goes; otherwise, when `max_total`
/// are open, the oldest of the address that holds the most (so a flood from one address closes
/// its own connections first). The newest is never refused: a client that completes its handshake
/// promptly gets in however many idle connections are opened around it.
[[nodiscard]] std::optional<std::uint64_t> handshake_to_evict(std::span<const handshaking_peer> open,
                                                              std::span<const std::uint8_t> address,
                                                              std::uint32_t max_total, std::uint32_t max_per_address);

}  // namespace knotstream::daemon
