#pragma once
/// \file
/// step_state: whether a version 2 reader is *in step* with its session (docs/protocol.md §9.3),
/// i.e. has every session record since the DESCRIPTOR that started its session or since its last
/// SYNC with a state, so that a SYNC may reach it bare. The one statement of that rule: the
/// recording writer and reader keep one for the file's reader, the daemon one for each version 2
/// client. Pure value type; never throws.

namespace knotstream::protocol {

class step_state {
 public:
  /// A DESCRIPTOR reached the reader. `new_session`: it starts a session the reader was not in (a
  /// fresh decoder matches the session's fresh encoder); a new epoch of the same session changes
  /// nothing.
  constexpr void on_descriptor(bool new_session) noexcept {
    if (new_session) in_step_ = true;
  }
  /// A SYNC reached the reader: with its state it puts the reader in step; bare, it changes nothing.
  constexpr void on_sync(bool with_state) noexcept {
    if (with_state) in_step_ = true;
  }
  /// A SKIP reached the reader: records are missing, its decoder is behind until a SYNC with a state.
  constexpr void on_skip() noexcept { in_step_ = false; }
  /// What the reader has is unknown (a client that subscribed or resumed): not in step.
  constexpr void reset() noexcept { in_step_ = false; }

  /// True when the reader has every record since its DESCRIPTOR or its last SYNC with a state.
  [[nodiscard]] constexpr bool in_step() const noexcept { return in_step_; }
  /// True when the next SYNC may go to the reader bare: it is in step and the SYNC is not a seek
  /// point (a SYNC that keeps its state for every reader, §9.5 and §9.7).
  [[nodiscard]] constexpr bool sync_may_be_bare(bool seek_point) const noexcept { return in_step_ && !seek_point; }

 private:
  bool in_step_ = false;
};

}  // namespace knotstream::protocol
