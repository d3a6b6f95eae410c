// `footscan sim serve`: the simulated rig as GigE Vision cameras on the network, so the real
// Aravis backend (drivers/aravis) and `footscan capture` record it like the lab's cameras.
//
// Every framesets of the scene is rendered first (rendering takes seconds per frameset; a
// camera must answer a trigger within a frame period), then each rig camera is hosted as an
// Aravis fake GigE Vision camera (ArvGvFakeCamera, aravis-0.8) on its own loopback address
// (first_address, first_address + 1, ...; tools/ci/setup-loopback.sh adds 127.0.0.2-9), with
// the rig camera's sensor size. Its fill-pattern callback serves the rendered frames in order:
// the n-th frame a camera emits (free-running or on a software trigger) is frameset n of the
// scene, modulo the frameset count when looping. Mono8; a ROI smaller than the sensor gets the
// matching window of the rendered image.
#pragma once

#include <atomic>
#include <memory>
#include <string>
#include <vector>

#include "core/progress.h"
#include "sim/render.h"
#include "sim/sim_scene_file.h"

namespace footscan {

struct SimServeOptions {
  std::string first_address = "127.0.0.2";  // camera i serves on this IPv4 address + i
  std::string serial_prefix = "FSSIM";      // serial of camera i: prefix + rig camera id
  bool loop = true;                         // after the last frameset, serve the first again
  ProgressReporter::Mode progress = ProgressReporter::Mode::kNever;  // while rendering
};

struct ServedCamera {
  camera_id_t camera_id = 0;  // the rig's
  std::string name;           // the rig camera's name
  std::string address;        // IPv4 on loopback
  std::string serial;
  std::string uri;            // "aravis:<address>", what a capture config names
  int width = 0, height = 0;  // sensor size, px
};

class SimServer {
 public:
  // Renders the scene and starts the cameras. Throws InvalidArgument for a bad scene or
  // address, IoError naming the address if a fake camera cannot start (the address is not on
  // this host, or another process serves it).
  SimServer(const SimScene& scene, const SimServeOptions& options = {});
  ~SimServer();  // stops every camera
  SimServer(const SimServer&) = delete;
  SimServer& operator=(const SimServer&) = delete;

  const std::vector<ServedCamera>& cameras() const { return cameras_; }
  const Rig& rig() const;
  int num_framesets() const { return static_cast<int>(framesets_.size()); }
  const FramesetRender& frameset(int k) const { return framesets_.at(static_cast<size_t>(k)); }
  uint64_t frames_served(size_t camera) const;  // frames camera `camera` emitted so far

  // A capture configuration (capture/capture_config.h format) that records the served cameras
  // with the software trigger: names, URIs, rig ids and full-sensor ROIs.
  nlohmann::json CaptureConfigJson(const std::string& output, double frame_rate_hz,
                                   uint64_t frame_count) const;

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
  std::vector<ServedCamera> cameras_;
  std::vector<FramesetRender> framesets_;
};

}  // namespace footscan
