// The Aravis backend: enumeration and opening. Cameras are named by Aravis' device id
// ("<vendor>-<model>-<serial>" for GigE Vision) or by IP address; both open the same camera.
#include "drivers/aravis/aravis_backend.h"

#include <fmt/format.h>

#include <mutex>

#include "core/logging.h"
#include "drivers/aravis/aravis_internal.h"

namespace footscan {

Status StatusFromGError(GError*& error, std::string_view context) {
  if (error == nullptr) return Status::Ok();
  StatusCode code = StatusCode::kInternal;
  if (error->domain == ARV_DEVICE_ERROR) {
    switch (error->code) {
      case ARV_DEVICE_ERROR_TIMEOUT:
      case ARV_DEVICE_ERROR_TRANSFER_ERROR:
      case ARV_DEVICE_ERROR_NOT_CONNECTED:
      case ARV_DEVICE_ERROR_NOT_CONTROLLER:
        code = StatusCode::kUnavailable;
        break;
      case ARV_DEVICE_ERROR_NOT_FOUND:
        code = StatusCode::kNotFound;
        break;
      case ARV_DEVICE_ERROR_FEATURE_NOT_FOUND:
      case ARV_DEVICE_ERROR_INVALID_PARAMETER:
        code = StatusCode::kInvalidArgument;
        break;
      default:
        break;
    }
  } else if (error->domain == ARV_GC_ERROR) {
    code = StatusCode::kInvalidArgument;
  }
  Status status(code, fmt::format("{}: {}", context, error->message));
  g_clear_error(&error);
  return status;
}

namespace {

// Aravis' device list is process-global; enumeration and opening go through one mutex.
std::mutex& AravisListMutex() {
  static std::mutex mutex;
  return mutex;
}

class AravisBackend final : public CameraBackend {
 public:
  explicit AravisBackend(const AravisBackendOptions& options) {
    std::lock_guard lock(AravisListMutex());
    if (!options.gige_vision) arv_disable_interface("GigEVision");
    if (!options.usb3_vision) arv_disable_interface("USB3Vision");
    if (options.fake_interface) arv_enable_interface("Fake");
  }

  std::string_view scheme() const override { return "aravis"; }

  Expected<std::vector<CameraInfo>> Enumerate() override {
    std::vector<std::string> ids;
    {
      std::lock_guard lock(AravisListMutex());
      arv_update_device_list();
      unsigned n = arv_get_n_devices();
      for (unsigned i = 0; i < n; ++i) {
        const char* id = arv_get_device_id(i);
        if (id != nullptr) ids.emplace_back(id);
      }
    }
    std::vector<CameraInfo> infos;
    for (const std::string& id : ids) {
      GError* error = nullptr;
      ArvCamera* camera = arv_camera_new(id.c_str(), &error);
      if (camera == nullptr) {
        Status status = StatusFromGError(error, "aravis:" + id);
        FOOTSCAN_LOG_WARN("drivers", "enumeration skips {}", status.ToString());
        continue;
      }
      infos.push_back(ReadAravisCameraInfo(camera, id));
      g_object_unref(camera);
    }
    return infos;
  }

  Expected<std::unique_ptr<CameraDevice>> Open(std::string_view id) override {
    if (id.empty()) {
      return Status(StatusCode::kInvalidArgument,
                    "aravis camera URI needs an id: 'aravis:<device-id or IP address>'");
    }
    std::string name(id);
    GError* error = nullptr;
    ArvCamera* camera = nullptr;
    {
      std::lock_guard lock(AravisListMutex());
      camera = arv_camera_new(name.c_str(), &error);
    }
    if (camera == nullptr) {
      Status status = StatusFromGError(error, "aravis:" + name);
      return Status(StatusCode::kNotFound,
                    status.message() + " (is the camera powered and on this host's subnet? "
                                       "`footscan devices` lists what Aravis can see)");
    }
    CameraInfo info = ReadAravisCameraInfo(camera, name);
    return CreateAravisCameraDevice(camera, std::move(info));
  }
};

}  // namespace

CameraInfo ReadAravisCameraInfo(ArvCamera* camera, const std::string& id) {
  CameraInfo info;
  info.uri = "aravis:" + id;
  info.backend = "aravis";
  GError* error = nullptr;
  auto text = [&](const char* value) {
    g_clear_error(&error);
    return std::string(value != nullptr ? value : "");
  };
  info.vendor = text(arv_camera_get_vendor_name(camera, &error));
  info.model = text(arv_camera_get_model_name(camera, &error));
  info.serial = text(arv_camera_get_device_serial_number(camera, &error));
  if (arv_camera_is_gv_device(camera)) {
    info.transport = "GigE Vision";
    ArvDevice* device = arv_camera_get_device(camera);
    GSocketAddress* address = arv_gv_device_get_device_address(ARV_GV_DEVICE(device));
    if (address != nullptr) {
      GInetAddress* inet = g_inet_socket_address_get_address(G_INET_SOCKET_ADDRESS(address));
      char* string = g_inet_address_to_string(inet);
      info.address = string;
      g_free(string);
    }
  } else if (arv_camera_is_uv_device(camera)) {
    info.transport = "USB3 Vision";
  } else {
    info.transport = "Aravis fake";
  }
  gint width = 0, height = 0;
  arv_camera_get_sensor_size(camera, &width, &height, &error);
  g_clear_error(&error);
  info.sensor_width = width;
  info.sensor_height = height;

  guint n = 0;
  const char** formats = arv_camera_dup_available_pixel_formats_as_strings(camera, &n, &error);
  g_clear_error(&error);
  for (guint i = 0; formats != nullptr && i < n; ++i) {
    if (std::optional<PixelFormat> format = ParsePixelFormat(formats[i])) {
      info.pixel_formats.push_back(*format);
    }
  }
  g_free(formats);

  info.trigger_modes.push_back(TriggerMode::kFreeRun);
  if (arv_camera_is_software_trigger_supported(camera, nullptr)) {
    info.trigger_modes.push_back(TriggerMode::kSoftware);
  }
  const char** sources = arv_camera_dup_available_trigger_sources(camera, &n, &error);
  g_clear_error(&error);
  for (guint i = 0; sources != nullptr && i < n; ++i) {
    std::string source = sources[i];
    if (source != "Software") info.trigger_lines.push_back(source);
  }
  g_free(sources);
  if (!info.trigger_lines.empty()) info.trigger_modes.push_back(TriggerMode::kHardware);

  info.ptp_capable = arv_camera_is_feature_available(camera, "PtpEnable", nullptr) ||
                     arv_camera_is_feature_available(camera, "GevIEEE1588", nullptr);
  return info;
}

std::unique_ptr<CameraBackend> CreateAravisBackend(const AravisBackendOptions& options) {
  return std::make_unique<AravisBackend>(options);
}

}  // namespace footscan
