#include "drivers/camera_manager.h"

#include <fmt/format.h>

#include <utility>

#include "core/logging.h"
#include "drivers/aravis/aravis_backend.h"
#include "drivers/sim/sim_trigger.h"
#include "drivers/usb_trigger/usb_trigger_box.h"
#include "drivers/v4l2/v4l2_backend.h"

namespace footscan {

Expected<ParsedUri> ParseDeviceUri(std::string_view uri) {
  size_t colon = uri.find(':');
  if (colon == std::string_view::npos || colon == 0) {
    return Status(StatusCode::kInvalidArgument,
                  fmt::format("device URI '{}': expected '<scheme>:<id>', e.g. 'sim:cam0', "
                              "'aravis:192.168.1.20', 'v4l2:/dev/video0'",
                              uri));
  }
  return ParsedUri{std::string(uri.substr(0, colon)), std::string(uri.substr(colon + 1))};
}

CameraManager::CameraManager() = default;
CameraManager::~CameraManager() = default;
CameraManager::CameraManager(CameraManager&&) noexcept = default;
CameraManager& CameraManager::operator=(CameraManager&&) noexcept = default;

CameraManager CameraManager::CreateDefault(const DefaultBackendOptions& options) {
  CameraManager manager;
  (void)manager.AddBackend(CreateSimBackend(options.sim_cameras));
  (void)manager.AddTriggerBackend(CreateSimTriggerBackend(options.sim_trigger_wires));
  if (options.aravis) (void)manager.AddBackend(CreateAravisBackend());
  if (options.v4l2) (void)manager.AddBackend(CreateV4l2Backend());
  if (options.usb_trigger) (void)manager.AddTriggerBackend(CreateUsbTriggerBackend());
  return manager;
}

Status CameraManager::AddBackend(std::unique_ptr<CameraBackend> backend) {
  if (!backend) return Status(StatusCode::kInvalidArgument, "AddBackend: null backend");
  for (const auto& existing : backends_) {
    if (existing->scheme() == backend->scheme()) {
      return Status(StatusCode::kAlreadyExists,
                    fmt::format("a camera backend for scheme '{}' is already registered",
                                backend->scheme()));
    }
  }
  backends_.push_back(std::move(backend));
  return Status::Ok();
}

Status CameraManager::AddTriggerBackend(std::unique_ptr<TriggerBackend> backend) {
  if (!backend) return Status(StatusCode::kInvalidArgument, "AddTriggerBackend: null backend");
  for (const auto& existing : trigger_backends_) {
    if (existing->scheme() == backend->scheme()) {
      return Status(StatusCode::kAlreadyExists,
                    fmt::format("a trigger backend for scheme '{}' is already registered",
                                backend->scheme()));
    }
  }
  trigger_backends_.push_back(std::move(backend));
  return Status::Ok();
}

std::vector<std::string> CameraManager::CameraSchemes() const {
  std::vector<std::string> schemes;
  for (const auto& backend : backends_) schemes.emplace_back(backend->scheme());
  return schemes;
}

std::vector<std::string> CameraManager::TriggerSchemes() const {
  std::vector<std::string> schemes;
  for (const auto& backend : trigger_backends_) schemes.emplace_back(backend->scheme());
  return schemes;
}

DeviceList CameraManager::ListDevices() {
  DeviceList list;
  for (const auto& backend : backends_) {
    Expected<std::vector<CameraInfo>> cameras = backend->Enumerate();
    if (!cameras) {
      list.errors.push_back(cameras.status().WithContext(std::string(backend->scheme())));
      continue;
    }
    for (CameraInfo& info : *cameras) list.cameras.push_back(std::move(info));
  }
  for (const auto& backend : trigger_backends_) {
    Expected<std::vector<TriggerSourceInfo>> sources = backend->Enumerate();
    if (!sources) {
      list.errors.push_back(sources.status().WithContext(std::string(backend->scheme())));
      continue;
    }
    for (TriggerSourceInfo& info : *sources) list.trigger_sources.push_back(std::move(info));
  }
  return list;
}

Expected<std::shared_ptr<Camera>> CameraManager::OpenCamera(std::string_view uri) {
  Expected<ParsedUri> parsed = ParseDeviceUri(uri);
  if (!parsed) return parsed.status();
  for (const auto& backend : backends_) {
    if (backend->scheme() != parsed->scheme) continue;
    Expected<std::unique_ptr<CameraDevice>> device = backend->Open(parsed->id);
    if (!device) return device.status();
    FOOTSCAN_LOG_DEBUG("drivers", "opened camera {}", uri);
    return std::make_shared<Camera>(std::move(*device));
  }
  return Status(StatusCode::kNotFound,
                fmt::format("camera '{}': no backend for scheme '{}' (registered: {})", uri,
                            parsed->scheme, fmt::join(CameraSchemes(), ", ")));
}

Expected<std::unique_ptr<TriggerSource>> CameraManager::OpenTriggerSource(std::string_view uri) {
  Expected<ParsedUri> parsed = ParseDeviceUri(uri);
  if (!parsed) return parsed.status();
  for (const auto& backend : trigger_backends_) {
    if (backend->scheme() == parsed->scheme) return backend->Open(parsed->id);
  }
  return Status(StatusCode::kNotFound,
                fmt::format("trigger source '{}': no backend for scheme '{}' (registered: {})",
                            uri, parsed->scheme, fmt::join(TriggerSchemes(), ", ")));
}

}  // namespace footscan
