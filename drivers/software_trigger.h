// SoftwareTriggerSource: a TriggerSource that fires by sending a software trigger
// (GenICam TriggerSoftware, or the sim/V4L2 equivalent) to each attached camera in
// TriggerMode::kSoftware, one pulse to all cameras in attach order. Pulse times are the host's
// CLOCK_MONOTONIC just before the first camera is triggered, so the spread between cameras is
// the time to send N commands (tens of microseconds on loopback, more on a real network).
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
