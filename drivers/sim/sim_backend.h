// The sim camera backend ("sim:<name>"): virtual cameras that obey the same configuration,
// state machine and trigger semantics as real ones (free-run at a frame rate, software
// trigger, hardware trigger from a sim trigger source on a named wire) and fill their frames
// from a SimFrameSource. sim/ plugs its renderer in as the source; until then, or for tests,
// a test-pattern source draws moving content. The source renders straight into the frame's
// pooled buffer: zero copies per frame.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "core/image.h"
#include "core/status.h"
#include "drivers/camera.h"
#include "drivers/camera_backend.h"

namespace footscan {

// What a sim camera asks its source for one frame.
struct SimFrameRequest {
  std::string camera_name;        // "cam0" (the URI is "sim:cam0")
  frame_id_t sequence = 0;        // frame number since Start()
  pulse_id_t pulse_id = kInvalidId<pulse_id_t>;  // hardware/software trigger pulse, if any
  int64_t time_ns = 0;            // sim clock (TimestampClock::kSimulated) of the exposure start
  double exposure_s = 0.0;
  double gain_db = 0.0;
  PixelFormat pixel_format = PixelFormat::kMono8;  // kMono8 or kMono16
  Roi roi;                        // the configured ROI on the sensor
};

// Fills sim frames. Called from the camera's acquisition thread; one source may serve several
// cameras, each from its own thread, so Render must be thread-safe.
class SimFrameSource {
 public:
  virtual ~SimFrameSource() = default;
  // Writes the frame into `out` (roi.width x roi.height, the request's format).
  virtual Status Render(const SimFrameRequest& request, const ImageView& out) = 0;
};

// A moving test pattern: a diagonal gradient that scrolls one pixel per frame, a bright square
// moving across the image, and the frame sequence encoded in the first row (8 pixels, 1 byte
// each, little-endian; 16-bit formats use the low byte). Deterministic.
std::shared_ptr<SimFrameSource> CreateTestPatternSource();
// The sequence number encoded by the test pattern in the first row of `image`.
uint64_t DecodeTestPatternSequence(const ImageView& image);

struct SimCameraSpec {
  std::string name = "cam0";          // URI "sim:<name>"; unique within the backend
  std::string vendor = "footscan";
  std::string model = "SimCam";
  std::string serial;                 // "" -> "SIM-<name>"
  int sensor_width = 1280;            // pixels
  int sensor_height = 1024;           // pixels
  std::vector<PixelFormat> pixel_formats = {PixelFormat::kMono8, PixelFormat::kMono16};
  double exposure_min_s = 10e-6;      // seconds
  double exposure_max_s = 1.0;        // seconds
  double exposure_step_s = 1e-6;      // seconds (exposures round to this step)
  double gain_max_db = 24.0;          // dB
  double max_frame_rate_hz = 120.0;   // Hz
  int roi_step = 8;                   // ROI offset and size increment, pixels
  std::string trigger_wire = "rig";   // sim trigger wire it listens to in kHardware mode
  std::shared_ptr<SimFrameSource> source;  // null -> the test pattern
};

// A backend serving `cameras` (names must be unique; Open fails with kNotFound otherwise).
std::unique_ptr<CameraBackend> CreateSimBackend(std::vector<SimCameraSpec> cameras);

}  // namespace footscan
