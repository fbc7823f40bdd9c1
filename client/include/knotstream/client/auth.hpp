#pragma once
/// \file
/// The cryptography of the handshake (docs/protocol.md §5.2): HMAC-SHA256 proofs and nonces,
/// computed with OpenSSL. Shared by the client and (for verification) the daemon.

#include <array>
#include <cstdint>
#include <span>
#include <string_view>

#include "knotstream/protocol/records.hpp"

namespace knotstream::client {

/// HMAC-SHA256 of `message` keyed with `key`. Thread-safe; never throws.
std::array<std::uint8_t, 32> hmac_sha256(std::span<const std::uint8_t> key,
                                         std::span<const std::uint8_t> message) noexcept;

/// The client's proof for a CHALLENGE, from the pre-shared token.
protocol::bytes client_proof(std::string_view token, const protocol::nonce& server_nonce,
                             const protocol::nonce& client_nonce, const protocol::session_id& session,
                             protocol::role role, std::string_view client_name);

/// The server's proof (the client checks it; the daemon produces it).
protocol::bytes server_proof(std::string_view token, const protocol::nonce& server_nonce,
                             const protocol::nonce& client_nonce, const protocol::session_id& session,
                             protocol::role role);

/// Fresh random bytes from the operating system's CSPRNG (via OpenSSL). Throws std::runtime_error
/// if the generator fails (it does not on a working system).
protocol::nonce random_nonce();

}  // namespace knotstream::client
