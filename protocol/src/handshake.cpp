#include "knotstream/protocol/handshake.hpp"

#include <algorithm>

namespace knotstream::protocol {
namespace {

constexpr std::string_view k_client_label = "knotstream-v1-client";
constexpr std::string_view k_server_label = "knotstream-v1-server";

std::vector<std::uint8_t> common(std::string_view label, const nonce& server_nonce,
                                 const nonce& client_nonce, const session_id& session, role r) {
  std::vector<std::uint8_t> m(label.begin(), label.end());
  m.insert(m.end(), server_nonce.begin(), server_nonce.end());
  m.insert(m.end(), client_nonce.begin(), client_nonce.end());
  m.insert(m.end(), session.begin(), session.end());
  m.push_back(static_cast<std::uint8_t>(r));
  return m;
}

}  // namespace

std::optional<std::uint16_t> negotiate_version(std::uint16_t client_min, std::uint16_t client_max,
                                               std::uint16_t server_min, std::uint16_t server_max) noexcept {
  const std::uint16_t v = std::min(client_max, server_max);
  if (v < std::max(client_min, server_min) || v == 0) return std::nullopt;
  return v;
}

std::vector<std::uint8_t> client_proof_message(const nonce& server_nonce, const nonce& client_nonce,
                                               const session_id& session, role client_role,
                                               std::string_view client_name) {
  auto m = common(k_client_label, server_nonce, client_nonce, session, client_role);
  m.insert(m.end(), client_name.begin(), client_name.end());
  return m;
}

std::vector<std::uint8_t> server_proof_message(const nonce& server_nonce, const nonce& client_nonce,
                                               const session_id& session, role client_role) {
  return common(k_server_label, server_nonce, client_nonce, session, client_role);
}

bool proofs_equal(std::span<const std::uint8_t> a, std::span<const std::uint8_t> b) noexcept {
  if (a.size() != b.size()) return false;
  std::uint8_t diff = 0;
  for (std::size_t i = 0; i < a.size(); ++i) diff = static_cast<std::uint8_t>(diff | (a[i] ^ b[i]));
  return diff == 0;
}

}  // namespace knotstream::protocol
