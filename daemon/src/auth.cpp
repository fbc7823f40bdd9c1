#include "knotstream/daemon/auth.hpp"

#include <openssl/evp.h>
#include <openssl/hmac.h>
#include <openssl/rand.h>

#include <fstream>
#include <iterator>
#include <stdexcept>

#include "knotstream/protocol/handshake.hpp"

namespace knotstream::daemon {

std::vector<std::uint8_t> hmac_sha256(std::span<const std::uint8_t> key, std::span<const std::uint8_t> message) {
  std::vector<std::uint8_t> out(EVP_MAX_MD_SIZE);
  unsigned int len = 0;
  static const std::uint8_t empty = 0;
  HMAC(EVP_sha256(), key.empty() ? &empty : key.data(), static_cast<int>(key.size()),
       message.empty() ? &empty : message.data(), message.size(), out.data(), &len);
  out.resize(len);
  return out;
}

void random_bytes(std::span<std::uint8_t> out) {
  if (RAND_bytes(out.data(), static_cast<int>(out.size())) != 1) throw std::runtime_error("no random bytes (OpenSSL RAND_bytes failed)");
}

std::vector<std::uint8_t> read_token_file(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error("auth.token_file: cannot read " + path.string());
  std::vector<std::uint8_t> t((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  while (!t.empty() && (t.back() == '\n' || t.back() == '\r')) t.pop_back();
  if (t.empty()) throw std::runtime_error("auth.token_file: " + path.string() + " is empty");
  return t;
}

protocol::bytes client_proof(std::span<const std::uint8_t> token, const protocol::challenge& c,
                             const protocol::nonce& client_nonce, protocol::role r, const std::string& name) {
  return hmac_sha256(token, protocol::client_proof_message(c.server_nonce, client_nonce, c.session, r, name));
}

protocol::bytes server_proof(std::span<const std::uint8_t> token, const protocol::challenge& c,
                             const protocol::nonce& client_nonce, protocol::role r) {
  return hmac_sha256(token, protocol::server_proof_message(c.server_nonce, client_nonce, c.session, r));
}

}  // namespace knotstream::daemon
