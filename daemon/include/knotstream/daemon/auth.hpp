#pragma once
/// \file
/// The daemon's side of the handshake's cryptography (docs/protocol.md §5.2): random nonces and
/// session ids (OpenSSL's CSPRNG) and the token file. The proofs themselves are
/// knotstream::protocol's (protocol/auth.hpp), shared with the client. Thread-safe.

#include <cstdint>
#include <filesystem>
#include <span>
#include <string>
#include <vector>

#include "knotstream/protocol/auth.hpp"
#include "knotstream/protocol/records.hpp"

namespace knotstream::daemon {

/// Cryptographically random bytes. Throws std::runtime_error if the generator fails.
void random_bytes(std::span<std::uint8_t> out);
/// The token of a token file: its bytes without a trailing newline (CR/LF). Throws
/// std::runtime_error naming the file when it cannot be read or is empty.
std::vector<std::uint8_t> read_token_file(const std::filesystem::path& path);

/// The client's proof for a CHALLENGE (protocol::client_proof with the challenge's nonce and
/// session): what a test client sends.
inline protocol::bytes client_proof(std::span<const std::uint8_t> token, const protocol::challenge& c,
                                    const protocol::nonce& client_nonce, protocol::role r, const std::string& name) {
  return protocol::client_proof(token, c.server_nonce, client_nonce, c.session, r, name);
}

}  // namespace knotstream::daemon
