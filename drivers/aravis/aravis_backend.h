// The Aravis backend ("aravis:<device-id or IP>"): GigE Vision and USB3 Vision cameras
// through Aravis 0.8. Buffers come from the camera's BufferPool (zero copy), are popped with a
// timeout in an acquisition thread (stream callbacks are broken for USB3 in Aravis 0.8.26)
// and are always pushed back. GenICam feature names are resolved with the usual fallbacks
// (ExposureTime / ExposureTimeAbs / ...); vendor quirks stay in aravis/.
#pragma once

#include <memory>

#include "drivers/camera_backend.h"

namespace footscan {

struct AravisBackendOptions {
  bool gige_vision = true;   // enumerate GigE Vision cameras
  bool usb3_vision = true;   // enumerate USB3 Vision cameras
  bool fake_interface = false;  // Aravis' built-in "Fake" interface (tests)
};

std::unique_ptr<CameraBackend> CreateAravisBackend(const AravisBackendOptions& options = {});

}  // namespace footscan
