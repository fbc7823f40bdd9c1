#pragma once
/// \file
/// The daemon's frame sources are the drivers' (drivers::device_source over a serial or USB
/// link, drivers::replay_source): these functions build one from the configuration and say
/// what a connected one is (drivers::frame_source::identity()), for the session's DESCRIPTOR.

#include <memory>
#include <optional>

#include "knotstream/daemon/config.hpp"
#include "knotstream/drivers/frame_source.hpp"
#include "knotstream/session/session_pipeline.hpp"

namespace knotstream::daemon {

/// The source `c` describes, not started. Throws std::runtime_error naming the file or device
/// when it cannot be built (a recording that does not load, libusb that does not initialise) and
/// std::invalid_argument for a rate the source refuses.
[[nodiscard]] std::unique_ptr<drivers::frame_source> make_source(const source_config& c);

/// What a connected source is (drivers::frame_source::identity()), as the session names it:
/// markers, rate and device ("<model> fw <firmware>", from the device's identify reply, or
/// "replay"). nullopt before a device has identified itself. Thread-safe (called on the source's
/// thread).
[[nodiscard]] std::optional<session::source_identity> identity_of(const drivers::frame_source& s);

}  // namespace knotstream::daemon
