#include "knotstream/client/auth.hpp"

#include <openssl/evp.h>
#include <openssl/hmac.h>
#include <openssl/rand.h>

#include <stdexcept>

#include "knotstream/protocol/handshake.hpp"

namespace knotstream::client {
namespace {

std::span<const std::uint8_t> as_bytes(std::string_view s) {
  return {reinterpret_cast<const std::uint8_t*>(s.data()), s.size()};
}

protocol::bytes to_bytes(const std::array<std::uint8_t, 32>& a) { return {a.begin(), a.end()}; }

}  // namespace

std::array<std::uint8_t, 32> hmac_sha256(std::span<const std::uint8_t> key,
                                         std::span<const std::uint8_t> message) noexcept {
  std::array<std::uint8_t, 32> out{};
  unsigned int length = 0;
  // A null key pointer with length 0 is rejected by some OpenSSL versions: pass a valid one.
  static const std::uint8_t k_empty = 0;
  HMAC(EVP_sha256(), key.empty() ? &k_empty : key.data(), static_cast<int>(key.size()), message.data(),
       message.size(), out.data(), &length);
  return out;
}

protocol::bytes client_proof(std::string_view token, const protocol::nonce& server_nonce,
                             const protocol::nonce& client_nonce, const protocol::session_id& session,
                             protocol::role role, std::string_view client_name) {
  const auto m = protocol::client_proof_message(server_nonce, client_nonce, session, role, client_name);
  return to_bytes(hmac_sha256(as_bytes(token), m));
}

protocol::bytes server_proof(std::string_view token, const protocol::nonce& server_nonce,
                             const protocol::nonce& client_nonce, const protocol::session_id& session,
                             protocol::role role) {
  const auto m = protocol::server_proof_message(server_nonce, client_nonce, session, role);
  return to_bytes(hmac_sha256(as_bytes(token), m));
}

protocol::nonce random_nonce() {
  protocol::nonce n{};
  if (RAND_bytes(n.data(), static_cast<int>(n.size())) != 1) throw std::runtime_error("RAND_bytes failed");
  return n;
}

}  // namespace knotstream::client
