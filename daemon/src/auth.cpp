#include "knotstream/daemon/auth.hpp"

#include <openssl/rand.h>

#include <fstream>
#include <iterator>
#include <stdexcept>

namespace knotstream::daemon {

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

}  // namespace knotstream::daemon
