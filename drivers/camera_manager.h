// CameraManager: the registry of camera and trigger backends (libcamera's CameraManager).
// It enumerates every backend and opens cameras and trigger sources by URI,
// "<scheme>:<id>": "aravis:<device-id or IP>", "v4l2:/dev/video0", "sim:cam0",
// "sim-trigger:rig", "usb-trigger:<serial>".
//
//   CameraManager manager = CameraManager::CreateDefault();
//   DeviceList devices = manager.ListDevices();
//   Expected<std::shared_ptr<Camera>> camera = manager.OpenCamera("sim:cam0");
//
// Backends are added by code (AddBackend), so the sim module and other drivers plug in
// without the manager knowing them; CreateDefault() adds the standard ones. A backend that
// fails to enumerate does not hide the others: its error is listed in DeviceList::errors.
#pragma once

#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "core/status.h"
#include "drivers/camera.h"
#include "drivers/camera_backend.h"
#include "drivers/sim/sim_backend.h"
#include "drivers/trigger_source.h"

namespace footscan {

// Which standard backends CreateDefault() adds.
struct DefaultBackendOptions {
  bool aravis = true;                      // GigE Vision and USB3 Vision cameras
  bool v4l2 = true;                        // UVC cameras (/dev/video*)
  bool usb_trigger = true;                 // footscan USB trigger boxes (libusb)
  std::vector<SimCameraSpec> sim_cameras;  // sim cameras (test-pattern unless a source is set)
  std::vector<std::string> sim_trigger_wires = {"rig"};  // sim trigger sources, one per wire
};

// Everything found by ListDevices().
struct DeviceList {
  std::vector<CameraInfo> cameras;
  std::vector<TriggerSourceInfo> trigger_sources;
  std::vector<Status> errors;  // one per backend that failed to enumerate (with its scheme)
};

class CameraManager {
 public:
  CameraManager();  // no backends
  ~CameraManager();
  CameraManager(CameraManager&&) noexcept;
  CameraManager& operator=(CameraManager&&) noexcept;

  // The standard backends: "sim" (options.sim_cameras), "sim-trigger", "aravis", "v4l2",
  // "usb-trigger" (each real one can be switched off in the options).
  static CameraManager CreateDefault(const DefaultBackendOptions& options = {});

  // kAlreadyExists if a backend of that scheme is registered; kInvalidArgument for null.
  Status AddBackend(std::unique_ptr<CameraBackend> backend);
  Status AddTriggerBackend(std::unique_ptr<TriggerBackend> backend);

  std::vector<std::string> CameraSchemes() const;
  std::vector<std::string> TriggerSchemes() const;

  // Enumerates every backend.
  DeviceList ListDevices();
  // Opens a camera by URI: kInvalidArgument for a URI without a scheme, kNotFound for an
  // unknown scheme or camera. The camera starts in CameraState::kAcquired.
  Expected<std::shared_ptr<Camera>> OpenCamera(std::string_view uri);
  Expected<std::unique_ptr<TriggerSource>> OpenTriggerSource(std::string_view uri);

 private:
  std::vector<std::unique_ptr<CameraBackend>> backends_;
  std::vector<std::unique_ptr<TriggerBackend>> trigger_backends_;
};

// Splits "scheme:id" at the first colon; kInvalidArgument if there is none or the scheme
// is empty.
struct ParsedUri {
  std::string scheme;
  std::string id;
};
Expected<ParsedUri> ParseDeviceUri(std::string_view uri);

}  // namespace footscan
