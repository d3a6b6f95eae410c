// The sim trigger ("sim-trigger:<wire>"): a TriggerSource that fires pulses on a named wire
// in the process. Every running sim camera in TriggerMode::kHardware whose trigger line (or
// SimCameraSpec::trigger_wire when the line is "") names that wire exposes one frame per pulse
// and stamps it with the pulse id and the pulse time (TimestampClock::kSimulated), as a
// hardware trigger box wired to real cameras would.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "drivers/trigger_source.h"

namespace footscan {

// A trigger backend offering one sim trigger source per wire name.
std::unique_ptr<TriggerBackend> CreateSimTriggerBackend(std::vector<std::string> wires);

// A sim trigger source on `wire` (the same as opening "sim-trigger:<wire>").
std::unique_ptr<TriggerSource> CreateSimTriggerSource(const std::string& wire);

// The sim clock in ns (CLOCK_MONOTONIC since the first use in the process).
int64_t SimClockNowNs();

}  // namespace footscan
