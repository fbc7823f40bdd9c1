#pragma once
/// \file
/// replay_source: plays a recording (C3D/TRC through knotstream::formats, or a knotstream
/// recording .ksr decoded as a subscriber would: replay_file.hpp) as frames, paced at
/// the recording's rate or a chosen one (1…1000 Hz, resampled by a natural cubic spline when it
/// differs), or as fast as possible; optionally looping. For tests and demos.

#include <atomic>
#include <filesystem>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "knotstream/core/trajectory.hpp"
#include "knotstream/drivers/frame_source.hpp"
#include "knotstream/drivers/replay_file.hpp"

namespace knotstream::drivers {

struct replay_options {
  double rate_hz = 0;    ///< 0: the recording's rate; otherwise resampled to this rate (≤ 1000)
  bool paced = true;     ///< false: as fast as the sink takes frames
  bool loop = false;     ///< start again at the end (the counter runs on)
};

/// Resample every marker to `rate_hz` with a natural cubic spline through each run of valid
/// samples (runs of fewer than 2 samples are kept only where they fall on the new grid; gaps stay
/// gaps). Pure; for replay. Returns the input unchanged when the rates are equal.
[[nodiscard]] trajectory resample_cubic(const trajectory& in, double rate_hz);

class replay_source final : public frame_source {
 public:
  /// Throws std::invalid_argument for an empty recording, an unknown rate or a rate above 1000 Hz.
  replay_source(trajectory recording, replay_options options = {}, std::string name = "recording");
  /// Load a C3D, TRC or knotstream recording (.ksr), recognised by its content
  /// (load_replay_recording); throws std::runtime_error with the reader's message when it fails
  /// (a corrupt recording included). A knotstream recording cut short plays the frames recovered
  /// before the cut, and says so: cut() and warnings().
  static std::unique_ptr<replay_source> from_file(const std::filesystem::path& path, replay_options options = {});
  ~replay_source() override;

  void start(frame_sink& sink) override;
  void stop() override;
  [[nodiscard]] source_stats stats() const override;
  [[nodiscard]] std::string describe() const override;
  /// Model "replay", the recording's labels and the rate it plays at.
  [[nodiscard]] std::optional<source_identity> identity() const override;
  /// True once every frame of the recording was delivered (looping or not).
  [[nodiscard]] bool played_through() const override;
  /// One when the recording was cut short (cut()): the file, where, and the frames kept.
  [[nodiscard]] std::vector<std::string> warnings() const override;
  /// The frames played (after resampling).
  [[nodiscard]] const trajectory& recording() const { return rec_; }
  /// Where the recording from_file loaded was cut short, if it was.
  [[nodiscard]] const std::optional<recording_cut>& cut() const { return cut_; }

 private:
  void run(frame_sink& sink);

  trajectory rec_;
  replay_options options_;
  std::string name_;
  std::optional<recording_cut> cut_;
  std::thread thread_;
  std::atomic<bool> stop_{false};
  std::atomic<std::uint64_t> frames_{0};
};

}  // namespace knotstream::drivers
