#pragma once
/// \file
/// trial_records: what the records of a session say of the trial beyond its decoded samples (the
/// DESCRIPTOR's channel kinds and units, the PARAMETERS, the ANALOG_SETUP and ANALOG records),
/// gathered into a trajectory. Pure. Every reader that turns a recording into a trajectory (the
/// replay of .ksr files, `knotstream decode`) uses it, so that a decoded file holds the whole trial.

#include <optional>
#include <vector>

#include "knotstream/core/result.hpp"
#include "knotstream/core/trajectory.hpp"
#include "knotstream/protocol/records.hpp"

namespace knotstream::session {

/// Feed it every record of a session in order (the first PARAMETERS and ANALOG_SETUP count);
/// then apply() to the trajectory of its decoded frames. Not synchronised.
class trial_records {
 public:
  void on_record(const protocol::record& r);
  /// Set t's kinds and units from `d`'s channel table, its parameters and its analog channels,
  /// with the ANALOG numbers of its t.frames rows (from t.first_frame) in place; frames no ANALOG
  /// covers hold NaN. t.labels and t.frames must be set. Errors: analog data too large to hold.
  result<void> apply(const protocol::descriptor& d, trajectory& t) const;
  /// Analog samples the ANALOG records carry (all channels), for accounting.
  [[nodiscard]] std::uint64_t analog_values() const noexcept { return analog_values_; }

 private:
  std::optional<protocol::parameters> parameters_;
  std::optional<protocol::analog_setup> setup_;
  std::vector<protocol::analog> analog_;
  std::uint64_t analog_values_ = 0;
};

}  // namespace knotstream::session
