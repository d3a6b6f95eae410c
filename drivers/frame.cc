#include "drivers/frame.h"

#include <array>
#include <cstdlib>
#include <cstring>
#include <utility>

namespace footscan {
namespace {

constexpr size_t kAlignment = 64;

struct PixelFormatEntry {
  PixelFormat format;
  std::string_view name;
  int bytes_per_pixel;
};

constexpr std::array<PixelFormatEntry, 12> kPixelFormats = {{
    {PixelFormat::kMono8, "Mono8", 1},
    {PixelFormat::kMono10, "Mono10", 2},
    {PixelFormat::kMono12, "Mono12", 2},
    {PixelFormat::kMono16, "Mono16", 2},
    {PixelFormat::kBayerRG8, "BayerRG8", 1},
    {PixelFormat::kBayerGR8, "BayerGR8", 1},
    {PixelFormat::kBayerGB8, "BayerGB8", 1},
    {PixelFormat::kBayerBG8, "BayerBG8", 1},
    {PixelFormat::kRgb8, "RGB8", 3},
    {PixelFormat::kBgr8, "BGR8", 3},
    {PixelFormat::kYuyv, "YUYV", 2},
    {PixelFormat::kMjpeg, "MJPEG", 0},
}};

}  // namespace

std::string_view PixelFormatName(PixelFormat format) {
  for (const PixelFormatEntry& entry : kPixelFormats) {
    if (entry.format == format) return entry.name;
  }
  return "unknown";
}

std::optional<PixelFormat> ParsePixelFormat(std::string_view name) {
  for (const PixelFormatEntry& entry : kPixelFormats) {
    if (entry.name == name) return entry.format;
  }
  return std::nullopt;
}

int PixelFormatBytesPerPixel(PixelFormat format) {
  for (const PixelFormatEntry& entry : kPixelFormats) {
    if (entry.format == format) return entry.bytes_per_pixel;
  }
  return 0;
}

std::optional<ImageFormat> ImageFormatOf(PixelFormat format, int width, int height) {
  ImageFormat image{width, height, 1, SampleType::kU8};
  switch (format) {
    case PixelFormat::kMono8:
    case PixelFormat::kBayerRG8:
    case PixelFormat::kBayerGR8:
    case PixelFormat::kBayerGB8:
    case PixelFormat::kBayerBG8:
      return image;
    case PixelFormat::kMono10:
    case PixelFormat::kMono12:
    case PixelFormat::kMono16:
      image.sample = SampleType::kU16;
      return image;
    case PixelFormat::kRgb8:
    case PixelFormat::kBgr8:
      image.channels = 3;
      return image;
    case PixelFormat::kYuyv:
    case PixelFormat::kMjpeg:
      return std::nullopt;
  }
  return std::nullopt;
}

std::string_view FrameStatusName(FrameStatus status) {
  switch (status) {
    case FrameStatus::kComplete: return "complete";
    case FrameStatus::kMissingPackets: return "missing packets";
    case FrameStatus::kTimeout: return "timeout";
    case FrameStatus::kAborted: return "aborted";
    case FrameStatus::kError: return "error";
  }
  return "unknown";
}

std::string_view TimestampClockName(TimestampClock clock) {
  switch (clock) {
    case TimestampClock::kNone: return "none";
    case TimestampClock::kDeviceCounter: return "device counter";
    case TimestampClock::kPtp: return "ptp";
    case TimestampClock::kHostMonotonic: return "host monotonic";
    case TimestampClock::kSimulated: return "simulated";
  }
  return "unknown";
}

// ---------------------------------------------------------------------------------------------
// BufferPool

BufferPool::BufferPool(size_t count, size_t buffer_bytes)
    : count_(count),
      buffer_bytes_(buffer_bytes),
      slot_bytes_((buffer_bytes + kAlignment - 1) / kAlignment * kAlignment) {
  base_ = static_cast<uint8_t*>(std::aligned_alloc(kAlignment, slot_bytes_ * count_));
  free_.reserve(count_);
  // Hand out low indices first (the free list is a stack).
  for (size_t i = count_; i > 0; --i) free_.push_back(i - 1);
}

std::shared_ptr<BufferPool> BufferPool::Create(size_t count, size_t buffer_bytes) {
  if (count == 0 || buffer_bytes == 0) return nullptr;
  std::shared_ptr<BufferPool> pool(new BufferPool(count, buffer_bytes));
  if (pool->base_ == nullptr) return nullptr;
  return pool;
}

BufferPool::~BufferPool() { std::free(base_); }

std::optional<size_t> BufferPool::Acquire() {
  std::lock_guard lock(mutex_);
  if (free_.empty()) return std::nullopt;
  size_t index = free_.back();
  free_.pop_back();
  return index;
}

void BufferPool::Return(size_t index) {
  Recycler recycler;
  {
    std::lock_guard lock(mutex_);
    if (!recycler_) {
      free_.push_back(index);
      return;
    }
    recycler = recycler_;
  }
  recycler(index);
}

void BufferPool::MarkFree(size_t index) {
  std::lock_guard lock(mutex_);
  free_.push_back(index);
}

size_t BufferPool::FreeCount() const {
  std::lock_guard lock(mutex_);
  return free_.size();
}

void BufferPool::SetRecycler(Recycler recycler) {
  std::lock_guard lock(mutex_);
  recycler_ = std::move(recycler);
}

void BufferPool::ClearRecycler() {
  std::lock_guard lock(mutex_);
  recycler_ = nullptr;
}

// ---------------------------------------------------------------------------------------------
// Frame

Frame::Frame(std::shared_ptr<BufferPool> pool, size_t buffer_index, FrameMetadata metadata)
    : pool_(std::move(pool)), buffer_index_(buffer_index), metadata_(std::move(metadata)) {}

Frame::Frame(Frame&& other) noexcept
    : pool_(std::move(other.pool_)),
      buffer_index_(other.buffer_index_),
      metadata_(std::move(other.metadata_)) {
  other.pool_ = nullptr;
}

Frame& Frame::operator=(Frame&& other) noexcept {
  if (this != &other) {
    Release();
    pool_ = std::move(other.pool_);
    other.pool_ = nullptr;
    buffer_index_ = other.buffer_index_;
    metadata_ = std::move(other.metadata_);
  }
  return *this;
}

const uint8_t* Frame::data() const {
  return pool_ ? pool_->data(buffer_index_) : nullptr;
}

ImageView Frame::image() const {
  if (!pool_) return {};
  std::optional<ImageFormat> format =
      ImageFormatOf(metadata_.pixel_format, metadata_.width, metadata_.height);
  if (!format) return {};
  size_t stride = metadata_.stride_bytes ? metadata_.stride_bytes : format->MinStride();
  return ImageView(*format, pool_->data(buffer_index_), stride);
}

Image Frame::CopyImage() const {
  ImageView view = image();
  if (view.empty()) return {};
  return Image::CopyOf(view);
}

void Frame::Release() {
  if (!pool_) return;
  std::shared_ptr<BufferPool> pool = std::move(pool_);
  pool_ = nullptr;
  pool->Return(buffer_index_);
}

}  // namespace footscan
