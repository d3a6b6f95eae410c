#include "drivers/v4l2/v4l2_backend.h"

#include "core/logging.h"
#include "drivers/v4l2/v4l2_device.h"

namespace footscan {
namespace {

class V4l2Backend final : public CameraBackend {
 public:
  explicit V4l2Backend(const V4l2BackendOptions& options)
      : sys_(options.syscalls ? options.syscalls : KernelV4l2Syscalls()),
        paths_(options.device_paths),
        device_buffers_(options.device_buffers) {}

  std::string_view scheme() const override { return "v4l2"; }

  Expected<std::vector<CameraInfo>> Enumerate() override {
    std::vector<CameraInfo> cameras;
    for (const std::string& path : paths_.empty() ? sys_->ListDevices() : paths_) {
      Expected<std::unique_ptr<v4l2::V4l2Device>> device =
          v4l2::V4l2Device::Open(sys_, path, device_buffers_);
      if (device) {
        cameras.push_back((*device)->info());
      } else if (device.status().code() != StatusCode::kUnimplemented) {
        // Metadata nodes are skipped silently; a node that cannot be opened is worth a note.
        FOOTSCAN_LOG_DEBUG("drivers", "{}", device.status().ToString());
      }
    }
    return cameras;
  }

  Expected<std::unique_ptr<CameraDevice>> Open(std::string_view id) override {
    Expected<std::unique_ptr<v4l2::V4l2Device>> device =
        v4l2::V4l2Device::Open(sys_, std::string(id), device_buffers_);
    if (!device) return device.status();
    return std::unique_ptr<CameraDevice>(std::move(*device));
  }

 private:
  std::shared_ptr<V4l2Syscalls> sys_;
  std::vector<std::string> paths_;
  int device_buffers_;
};

}  // namespace

std::unique_ptr<CameraBackend> CreateV4l2Backend(const V4l2BackendOptions& options) {
  return std::make_unique<V4l2Backend>(options);
}

}  // namespace footscan
