// SoftwareTriggerSource: a TriggerSource that fires by sending a software trigger
// (GenICam TriggerSoftware, or the sim/V4L2 equivalent) to each attached camera in
// TriggerMode::kSoftware, one pulse to all cameras at once (a sender thread per camera).
// Pulse times are the host's CLOCK_MONOTONIC just before the cameras are triggered, so the
// spread between cameras is a thread wake-up plus one command (tens of microseconds on
// loopback, more on a real network). A camera that is disconnected, or has 8 pulses still
// waiting (a dead GigE camera makes every command wait for GVCP timeouts), misses the pulse;
// the others are not held up (docs/reliability.md, F4).
// Use it where there is no trigger box; the frames carry the pulse id.
#pragma once

#include <memory>
#include <vector>

#include "drivers/camera.h"
#include "drivers/trigger_source.h"

namespace footscan {

// Its URI is "software:"; it is not enumerated (it has no hardware to find).
std::unique_ptr<TriggerSource> CreateSoftwareTriggerSource(
    std::vector<std::shared_ptr<Camera>> cameras);

}  // namespace footscan
