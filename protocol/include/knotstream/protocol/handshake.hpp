#pragma once
/// \file
/// Pure helpers of the handshake (spec §5): version negotiation and the exact bytes that the
/// authentication proofs are HMAC-SHA256 of (the HMAC itself: auth.hpp).

#include <cstdint>
#include <optional>
#include <span>
#include <string_view>
#include <vector>

#include "knotstream/protocol/records.hpp"

namespace knotstream::protocol {

/// The version both sides speak (spec §5.1), or nullopt when the ranges do not meet.
std::optional<std::uint16_t> negotiate_version(std::uint16_t client_min, std::uint16_t client_max,
                                               std::uint16_t server_min,
                                               std::uint16_t server_max) noexcept;

/// The message of the client proof: "knotstream-v1-client" ‖ server_nonce ‖ client_nonce ‖
/// session_id ‖ role ‖ client_name.
std::vector<std::uint8_t> client_proof_message(const nonce& server_nonce, const nonce& client_nonce,
                                               const session_id& session, role client_role,
                                               std::string_view client_name);

/// The message of the server proof: "knotstream-v1-server" ‖ server_nonce ‖ client_nonce ‖
/// session_id ‖ role.
std::vector<std::uint8_t> server_proof_message(const nonce& server_nonce, const nonce& client_nonce,
                                               const session_id& session, role client_role);

/// Compare two proofs in time independent of where they differ. False when sizes differ.
bool proofs_equal(std::span<const std::uint8_t> a, std::span<const std::uint8_t> b) noexcept;

}  // namespace knotstream::protocol
