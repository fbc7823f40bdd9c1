#include "knotstream/protocol/auth.hpp"

#include <openssl/evp.h>
#include <openssl/hmac.h>

#include "knotstream/protocol/handshake.hpp"

namespace knotstream::protocol {

std::array<std::uint8_t, 32> hmac_sha256(std::span<const std::uint8_t> key,
                                         std::span<const std::uint8_t> message) noexcept {
  std::array<std::uint8_t, 32> out{};
  unsigned int length = 0;
  // A null pointer with length 0 is rejected by some OpenSSL versions: pass a valid one.
  static const std::uint8_t k_empty = 0;
  HMAC(EVP_sha256(), key.empty() ? &k_empty : key.data(), static_cast<int>(key.size()),
       message.empty() ? &k_empty : message.data(), message.size(), out.data(), &length);
  return out;
}

bytes client_proof(std::span<const std::uint8_t> token, const nonce& server_nonce, const nonce& client_nonce,
                   const session_id& session, role client_role, std::string_view client_name) {
  const auto mac = hmac_sha256(token, client_proof_message(server_nonce, client_nonce, session, client_role, client_name));
  return {mac.begin(), mac.end()};
}

bytes server_proof(std::span<const std::uint8_t> token, const nonce& server_nonce, const nonce& client_nonce,
                   const session_id& session, role client_role) {
  const auto mac = hmac_sha256(token, server_proof_message(server_nonce, client_nonce, session, client_role));
  return {mac.begin(), mac.end()};
}

bool client_proof_valid(std::span<const std::uint8_t> proof, std::span<const std::uint8_t> token,
                        const nonce& server_nonce, const nonce& client_nonce, const session_id& session,
                        role client_role, std::string_view client_name) {
  if (proof.size() != k_proof_size) return false;
  return proofs_equal(client_proof(token, server_nonce, client_nonce, session, client_role, client_name), proof);
}

}  // namespace knotstream::protocol
