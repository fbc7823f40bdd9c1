#pragma once
/// \file
/// peer_address: what the daemon's admission policy needs to know of a client's IP address, as
/// its bytes in network order (4 for IPv4, 16 for IPv6). An IPv6 listener on `::` sees IPv4 clients
/// as IPv4-mapped addresses (`::ffff:a.b.c.d`, RFC 4291 §2.5.5.2): they are the IPv4 address they
/// stand for, for the loopback rule and for per-address limits alike. Pure; never throws.

#include <cstdint>
#include <span>

namespace knotstream::daemon {

/// The address itself: an IPv4-mapped IPv6 address as its last 4 bytes (the IPv4 address), any
/// other address as given.
[[nodiscard]] std::span<const std::uint8_t> unmapped(std::span<const std::uint8_t> address) noexcept;

/// True for a loopback address: IPv4 127.0.0.0/8, IPv6 ::1, and an IPv4-mapped IPv4 loopback
/// address. False for anything else, including a span of neither 4 nor 16 bytes.
[[nodiscard]] bool is_loopback(std::span<const std::uint8_t> address) noexcept;

}  // namespace knotstream::daemon
