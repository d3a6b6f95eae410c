// Internals shared by the Aravis backend's files: GError conversion, camera description, and
// the camera device factory.
#pragma once

#include <arv.h>

#include <memory>
#include <string>
#include <string_view>

#include "core/status.h"
#include "drivers/camera_backend.h"

namespace footscan {

// Takes ownership of `error` (clears it); kUnavailable for transport failures and timeouts,
// kInvalidArgument for out-of-range writes, kInternal otherwise.
Status StatusFromGError(GError*& error, std::string_view context);

// Everything CameraInfo holds, read from an opened camera; `id` is the URI's id part.
CameraInfo ReadAravisCameraInfo(ArvCamera* camera, const std::string& id);

// Takes ownership of `camera` (one reference).
std::unique_ptr<CameraDevice> CreateAravisCameraDevice(ArvCamera* camera, CameraInfo info);

}  // namespace footscan
