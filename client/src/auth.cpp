#include "knotstream/client/auth.hpp"

#include <openssl/rand.h>

#include <stdexcept>

namespace knotstream::client {

protocol::nonce random_nonce() {
  protocol::nonce n{};
  if (RAND_bytes(n.data(), static_cast<int>(n.size())) != 1) throw std::runtime_error("RAND_bytes failed");
  return n;
}

}  // namespace knotstream::client
