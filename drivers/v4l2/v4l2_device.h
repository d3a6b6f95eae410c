// V4l2Device: one opened V4L2 capture node as a CameraDevice (see v4l2_backend.h for the
// behaviour). Internal to the backend; tests reach it through CreateV4l2Backend().
#pragma once

#include "drivers/camera_backend.h"
#include "drivers/v4l2/v4l2_syscalls.h"

#include <linux/videodev2.h>

#include <atomic>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <thread>
#include <vector>

namespace footscan::v4l2 {

class V4l2Device final : public CameraDevice {
 public:
  // Opens `path` and reads its capabilities and formats; kNotFound when there is no such
  // node, kUnimplemented when it is not a streaming video capture node.
  static Expected<std::unique_ptr<V4l2Device>> Open(std::shared_ptr<V4l2Syscalls> sys,
                                                    const std::string& path, int device_buffers);
  ~V4l2Device() override;

  const CameraInfo& info() const override { return info_; }
  ValidationResult Validate(CameraConfiguration& config) const override;
  Status Configure(const CameraConfiguration& config) override;
  size_t PayloadBytes() const override;
  Status Start(std::shared_ptr<BufferPool> pool, FrameSink& sink) override;
  Status Stop() override;
  Status Trigger(pulse_id_t pulse_id) override;
  void Close() override;

 private:
  struct Mapping {
    void* address = nullptr;
    size_t length = 0;
  };

  V4l2Device(std::shared_ptr<V4l2Syscalls> sys, std::string path, int fd, int device_buffers);
  Status ReadCapabilities();
  Status Errno(std::string_view call) const;  // status from errno, naming the device
  uint32_t ChooseFourcc(PixelFormat format) const;
  std::vector<double> FrameRates(uint32_t fourcc, int width, int height) const;
  Status SetExposure(double exposure_s);
  Status MapBuffers();
  void UnmapBuffers();
  void AcquisitionLoop();
  // Dequeues and delivers one buffer; false when acquisition must end.
  bool DeliverOne();
  void Disconnect(Status reason);

  std::shared_ptr<V4l2Syscalls> sys_;
  std::string path_;
  int fd_;
  int device_buffers_;
  CameraInfo info_;
  std::map<uint32_t, std::vector<std::pair<int, int>>> sizes_;  // fourcc -> discrete sizes
  std::optional<v4l2_queryctrl> exposure_;  // V4L2_CID_EXPOSURE_ABSOLUTE, if offered

  CameraConfiguration config_;
  v4l2_pix_format format_{};  // what S_FMT settled on
  bool configured_ = false;

  std::vector<Mapping> mappings_;
  std::shared_ptr<BufferPool> pool_;
  FrameSink* sink_ = nullptr;
  std::thread thread_;
  std::atomic<bool> stop_{false};
  bool streaming_ = false;
  bool disconnected_ = false;
  bool have_sequence_ = false;
  uint32_t last_sequence_ = 0;
  frame_id_t delivered_ = 0;
};

}  // namespace footscan::v4l2
