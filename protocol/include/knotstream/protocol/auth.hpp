#pragma once
/// \file
/// The handshake's proofs (spec §5.2): HMAC-SHA256, keyed with the pre-shared token, of the
/// messages handshake.hpp builds. The one implementation, used by the daemon (which checks a
/// client's proof and proves itself back) and the client (which does the converse). OpenSSL's
/// libcrypto underneath; pure otherwise (no I/O, no state). Random nonces stay in the shells.

#include <array>
#include <cstdint>
#include <span>
#include <string_view>

#include "knotstream/protocol/records.hpp"

namespace knotstream::protocol {

/// HMAC-SHA256 of `message` keyed with `key` (RFC 2104; any key length, empty included).
/// Thread-safe; never throws.
std::array<std::uint8_t, 32> hmac_sha256(std::span<const std::uint8_t> key,
                                         std::span<const std::uint8_t> message) noexcept;

/// The client's proof for a CHALLENGE: HMAC(token, client_proof_message(...)), k_proof_size bytes.
bytes client_proof(std::span<const std::uint8_t> token, const nonce& server_nonce, const nonce& client_nonce,
                   const session_id& session, role client_role, std::string_view client_name);

/// The server's proof for a HELLO: HMAC(token, server_proof_message(...)), k_proof_size bytes.
bytes server_proof(std::span<const std::uint8_t> token, const nonce& server_nonce, const nonce& client_nonce,
                   const session_id& session, role client_role);

/// Whether `proof` (a HELLO's) is the client proof for this token, compared in constant time.
/// False for a proof of the wrong size (an empty one included).
bool client_proof_valid(std::span<const std::uint8_t> proof, std::span<const std::uint8_t> token,
                        const nonce& server_nonce, const nonce& client_nonce, const session_id& session,
                        role client_role, std::string_view client_name);

/// The bytes of a text token (the client takes its token as a string).
inline std::span<const std::uint8_t> token_bytes(std::string_view token) noexcept {
  return {reinterpret_cast<const std::uint8_t*>(token.data()), token.size()};
}

}  // namespace knotstream::protocol
