// Frames and their buffers: what a Camera hands to its client.
//
// A camera owns a BufferPool of pre-allocated buffers (allocated once at Configure(), never
// per frame). The backend fills a free buffer and delivers it as a Frame; the Frame lends the
// buffer to the client and gives it back to the pool when it is destroyed or Release()d
// (libcamera's FrameBuffer / Aravis' push and pop queues). A client that keeps frames starves
// the pool: the camera then counts buffer underruns instead of blocking.
//
// Metadata travels apart from pixels (FrameMetadata): camera, sequence number, timestamps
// with the clock they come from, trigger pulse id when known, exposure, gain and a status
// that says whether the pixels are whole.
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/image.h"
#include "core/types.h"

namespace footscan {

// Pixel formats, named after GenICam's PFNC names. kMono10/kMono12 are unpacked into 16-bit
// little-endian samples (the low bits used). kYuyv and kMjpeg come from UVC cameras; they have
// no ImageFormat equivalent and are read through Frame::data().
enum class PixelFormat : uint8_t {
  kMono8,
  kMono10,
  kMono12,
  kMono16,
  kBayerRG8,
  kBayerGR8,
  kBayerGB8,
  kBayerBG8,
  kRgb8,
  kBgr8,
  kYuyv,
  kMjpeg,
};

// "Mono8", "BayerRG8", "YUYV", "MJPEG", ... (PFNC names).
std::string_view PixelFormatName(PixelFormat format);
// Inverse of PixelFormatName (case-sensitive); nullopt for an unknown name.
std::optional<PixelFormat> ParsePixelFormat(std::string_view name);
// Bytes per pixel for uncompressed formats (1, 2 or 3); 0 for kMjpeg (variable size).
int PixelFormatBytesPerPixel(PixelFormat format);
// The core ImageFormat holding this pixel format (Bayer as 1-channel, Rgb8 as 3-channel in
// R,G,B order); nullopt for kYuyv and kMjpeg.
std::optional<ImageFormat> ImageFormatOf(PixelFormat format, int width, int height);

// Whether a frame's pixels are whole (Aravis' ArvBufferStatus, condensed).
enum class FrameStatus : uint8_t {
  kComplete,        // every byte arrived
  kMissingPackets,  // some packets never arrived (even after resend): pixels partly stale
  kTimeout,         // the frame started but did not finish within the frame timeout
  kAborted,         // acquisition stopped while the frame was in flight
  kError,           // the transport reported another failure (size mismatch, ...)
};
std::string_view FrameStatusName(FrameStatus status);  // "complete", "missing packets", ...

// The clock a device timestamp is counted in. Host timestamps are always the host's
// CLOCK_MONOTONIC (std::chrono::steady_clock) in nanoseconds.
enum class TimestampClock : uint8_t {
  kNone,           // the device gave no timestamp; device_timestamp_ns is 0
  kDeviceCounter,  // the camera's own free-running counter, converted to ns; not synchronised
  kPtp,            // IEEE 1588 PTP time (ns since the PTP epoch), synchronised across cameras
  kHostMonotonic,  // the driver stamped it with the host's CLOCK_MONOTONIC (e.g. V4L2)
  kSimulated,      // simulated time of the sim rig (ns since the sim trigger's start)
};
std::string_view TimestampClockName(TimestampClock clock);  // "none", "device counter", ...

// Everything known about one frame, apart from its pixels.
struct FrameMetadata {
  std::string camera_uri;                            // "aravis:127.0.0.2", "sim:cam0"
  camera_id_t camera_id = kInvalidId<camera_id_t>;   // the rig's id (CameraConfiguration)
  frame_id_t sequence = 0;         // counts delivered frames from 0 at each Start()
  uint64_t device_frame_id = 0;    // the device's own frame/block counter (gaps = lost frames)
  int64_t device_timestamp_ns = 0;                   // in the clock below
  TimestampClock timestamp_clock = TimestampClock::kNone;
  int64_t host_timestamp_ns = 0;   // CLOCK_MONOTONIC when the backend received the frame
  pulse_id_t pulse_id = kInvalidId<pulse_id_t>;      // trigger pulse, when the backend knows it
  double exposure_s = 0.0;         // exposure in effect for this frame
  double gain_db = 0.0;            // analogue gain in effect for this frame
  FrameStatus status = FrameStatus::kComplete;
  uint32_t missing_packets = 0;    // packets lost for this frame (GigE Vision), 0 otherwise
  PixelFormat pixel_format = PixelFormat::kMono8;
  int width = 0;                   // pixels
  int height = 0;                  // pixels
  size_t stride_bytes = 0;         // bytes per row in the buffer
  size_t bytes_used = 0;           // payload bytes written into the buffer
};

// A fixed set of equal-sized, pre-allocated buffers shared by a camera's backend (which fills
// them) and its client (which holds them as Frames). Thread-safe. Buffers are 64-byte aligned.
//
// A backend that queues buffers to a device (Aravis' stream input queue) installs a recycler:
// a buffer the client returns then goes to the recycler instead of the free list, so it can be
// queued back to the device without a copy. ClearRecycler() (on Stop) sends later returns to
// the free list again.
class BufferPool {
 public:
  using Recycler = std::function<void(size_t index)>;

  // count >= 1 buffers of buffer_bytes >= 1 each.
  static std::shared_ptr<BufferPool> Create(size_t count, size_t buffer_bytes);
  ~BufferPool();
  BufferPool(const BufferPool&) = delete;
  BufferPool& operator=(const BufferPool&) = delete;

  size_t count() const { return count_; }
  size_t buffer_bytes() const { return buffer_bytes_; }
  uint8_t* data(size_t index) const { return base_ + index * slot_bytes_; }

  // Takes a free buffer (backend side); nullopt when all are lent or queued.
  std::optional<size_t> Acquire();
  // Returns a buffer (client side, through ~Frame): to the recycler if set, else free list.
  void Return(size_t index);
  // Marks a buffer free without going through the recycler (backend side).
  void MarkFree(size_t index);
  size_t FreeCount() const;

  void SetRecycler(Recycler recycler);
  void ClearRecycler();

 private:
  BufferPool(size_t count, size_t buffer_bytes);

  size_t count_;
  size_t buffer_bytes_;
  size_t slot_bytes_;
  uint8_t* base_ = nullptr;
  mutable std::mutex mutex_;
  std::vector<size_t> free_;
  Recycler recycler_;
};

// One delivered frame: metadata plus a buffer lent from the camera's pool. Move-only; the
// buffer goes back to the pool when the Frame is destroyed or Release()d. The pool outlives
// the camera if frames do, so a Frame stays readable after its camera is gone.
class Frame {
 public:
  Frame() = default;
  Frame(std::shared_ptr<BufferPool> pool, size_t buffer_index, FrameMetadata metadata);
  ~Frame() { Release(); }
  Frame(Frame&& other) noexcept;
  Frame& operator=(Frame&& other) noexcept;
  Frame(const Frame&) = delete;
  Frame& operator=(const Frame&) = delete;

  bool valid() const { return pool_ != nullptr; }
  const FrameMetadata& metadata() const { return metadata_; }
  FrameMetadata& mutable_metadata() { return metadata_; }

  // Raw payload (metadata().bytes_used bytes); nullptr for an invalid frame.
  const uint8_t* data() const;
  // Zero-copy view of the pixels; empty for kYuyv/kMjpeg and for invalid frames.
  ImageView image() const;
  // Deep copy of the pixels (empty Image for kYuyv/kMjpeg), for clients that keep frames.
  Image CopyImage() const;

  // Gives the buffer back to the pool now; the frame becomes invalid.
  void Release();

 private:
  std::shared_ptr<BufferPool> pool_;
  size_t buffer_index_ = 0;
  FrameMetadata metadata_;
};

}  // namespace footscan
