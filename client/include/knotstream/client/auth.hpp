#pragma once
/// \file
/// The cryptography of the handshake (docs/protocol.md §5.2) as the client uses it: the proofs
/// are knotstream::protocol's (protocol/auth.hpp, the one implementation the daemon uses too),
/// taken here with a text token; nonces come from the operating system's CSPRNG via OpenSSL.

#include <array>
#include <cstdint>
#include <span>
#include <string_view>

#include "knotstream/protocol/auth.hpp"
#include "knotstream/protocol/records.hpp"

namespace knotstream::client {

/// HMAC-SHA256 of `message` keyed with `key` (protocol::hmac_sha256). Thread-safe; never throws.
using protocol::hmac_sha256;

/// The client's proof for a CHALLENGE, from the pre-shared token.
inline protocol::bytes client_proof(std::string_view token, const protocol::nonce& server_nonce,
                                    const protocol::nonce& client_nonce, const protocol::session_id& session,
                                    protocol::role role, std::string_view client_name) {
  return protocol::client_proof(protocol::token_bytes(token), server_nonce, client_nonce, session, role, client_name);
}

/// The server's proof (the client checks it; the daemon produces it).
inline protocol::bytes server_proof(std::string_view token, const protocol::nonce& server_nonce,
                                    const protocol::nonce& client_nonce, const protocol::session_id& session,
                                    protocol::role role) {
  return protocol::server_proof(protocol::token_bytes(token), server_nonce, client_nonce, session, role);
}

/// Fresh random bytes from the operating system's CSPRNG (via OpenSSL). Throws std::runtime_error
/// if the generator fails (it does not on a working system).
protocol::nonce random_nonce();

}  // namespace knotstream::client
