#pragma once
/// \file
/// The handshake's cryptography (docs/protocol.md §5.2): HMAC-SHA256 proofs over the protocol's
/// proof messages, random nonces and session ids. OpenSSL underneath. Thread-safe.

#include <cstdint>
#include <filesystem>
#include <span>
#include <string>
#include <vector>

#include "knotstream/protocol/records.hpp"

namespace knotstream::daemon {

/// HMAC-SHA256 of `message` keyed with `key`: 32 bytes.
std::vector<std::uint8_t> hmac_sha256(std::span<const std::uint8_t> key, std::span<const std::uint8_t> message);
/// Cryptographically random bytes. Throws std::runtime_error if the generator fails.
void random_bytes(std::span<std::uint8_t> out);
/// The token of a token file: its bytes without a trailing newline (CR/LF). Throws
/// std::runtime_error naming the file when it cannot be read or is empty.
std::vector<std::uint8_t> read_token_file(const std::filesystem::path& path);

/// The client's proof for a CHALLENGE (what a client computes; the server checks it).
protocol::bytes client_proof(std::span<const std::uint8_t> token, const protocol::challenge& c,
                             const protocol::nonce& client_nonce, protocol::role r, const std::string& name);
/// The server's proof for a HELLO.
protocol::bytes server_proof(std::span<const std::uint8_t> token, const protocol::challenge& c,
                             const protocol::nonce& client_nonce, protocol::role r);

}  // namespace knotstream::daemon
