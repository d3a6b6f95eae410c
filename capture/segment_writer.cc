#include "capture/segment_writer.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <fmt/format.h>

#include <cerrno>
#include <chrono>
#include <cstdlib>
#include <cstring>

#include "capture/crc32c.h"
#include "core/logging.h"

namespace footscan {

namespace {

Status ErrnoStatus(int err, const std::string& what) {
  const StatusCode code = (err == ENOSPC || err == EDQUOT) ? StatusCode::kResourceExhausted
                                                           : StatusCode::kIoError;
  std::string message = fmt::format("{}: {}", what, std::strerror(err));
  if (code == StatusCode::kResourceExhausted) message += " (disk full: free space or use another disk)";
  return Status(code, message);
}

}  // namespace

Status SegmentWriterOptions::Check() const {
  if (segment_max_bytes < 2 * kRecordAlignment + kSegmentHeaderSize) {
    return Status(StatusCode::kInvalidArgument,
                  fmt::format("SegmentWriterOptions::segment_max_bytes = {}: must be >= {}",
                              segment_max_bytes, 2 * kRecordAlignment + kSegmentHeaderSize));
  }
  if (!(sync_interval_s >= 0.0)) {
    return Status(StatusCode::kInvalidArgument,
                  fmt::format("SegmentWriterOptions::sync_interval_s = {}: must be >= 0",
                              sync_interval_s));
  }
  return Status::Ok();
}

void RecordBuffer::Free::operator()(uint8_t* p) const { std::free(p); }

RecordBuffer::RecordBuffer(uint64_t payload_capacity) : payload_capacity_(payload_capacity) {
  const uint64_t size = RecordSizeFor(payload_capacity);
  auto* p = static_cast<uint8_t*>(std::aligned_alloc(kRecordAlignment, size));
  if (p == nullptr) throw std::bad_alloc();
  data_.reset(p);
}

std::string SegmentFileName(camera_id_t camera_id, uint32_t segment_number) {
  return fmt::format("segments/cam{:03}-{:04}.fsseg", camera_id, segment_number);
}

SegmentWriter::SegmentWriter(std::filesystem::path session, camera_id_t camera_id,
                             std::string camera_name, SegmentWriterOptions options)
    : session_(std::move(session)),
      camera_id_(camera_id),
      camera_name_(std::move(camera_name)),
      options_(options) {}

SegmentWriter::~SegmentWriter() { (void)Close(); }

Expected<std::unique_ptr<SegmentWriter>> SegmentWriter::Open(const std::filesystem::path& session,
                                                             camera_id_t camera_id,
                                                             std::string camera_name,
                                                             const SegmentWriterOptions& options) {
  if (Status s = options.Check(); !s.ok()) return s;
  std::error_code ec;
  std::filesystem::create_directories(session / "segments", ec);
  if (ec) {
    return Status(StatusCode::kIoError,
                  fmt::format("cannot create {}: {}", (session / "segments").string(), ec.message()));
  }
  std::unique_ptr<SegmentWriter> writer(
      new SegmentWriter(session, camera_id, std::move(camera_name), options));
  if (Status s = writer->OpenSegment(0); !s.ok()) return s;
  return writer;
}

Status SegmentWriter::Fail(Status status) {
  if (failure_.ok()) {
    failure_ = status;
    FOOTSCAN_LOG_ERROR("capture", "camera {}: stream stopped: {}", camera_id_, status.ToString());
  }
  return failure_;
}

Status SegmentWriter::OpenSegment(uint32_t number) {
  const std::string name = SegmentFileName(camera_id_, number);
  const std::filesystem::path path = session_ / name;
  const int flags = O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC;
  fd_ = -1;
  direct_active_ = false;
  if (options_.direct_io) {
    fd_ = ::open(path.c_str(), flags | O_DIRECT, 0644);
    direct_active_ = fd_ >= 0;
    if (fd_ < 0 && errno != EINVAL) return Fail(ErrnoStatus(errno, "cannot create " + path.string()));
  }
  if (fd_ < 0) fd_ = ::open(path.c_str(), flags, 0644);
  if (fd_ < 0) return Fail(ErrnoStatus(errno, "cannot create " + path.string()));
  segments_.push_back(SegmentInfo{name, number, 0, 0});
  offset_ = 0;
  allocated_ = 0;
  SegmentHeader header{camera_id_, number, RealtimeNs(), camera_name_};
  RecordBuffer page(kSegmentHeaderSize - kRecordHeaderSize);
  EncodeSegmentHeader(header, page.data());
  if (Status s = Reserve(kSegmentHeaderSize); !s.ok()) return s;
  if (Status s = WriteAt(page.data(), kSegmentHeaderSize, 0); !s.ok()) return s;
  offset_ = kSegmentHeaderSize;
  last_sync_ns_ = MonotonicNs();
  return Status::Ok();
}

Status SegmentWriter::Reserve(uint64_t end) {
  if (end <= allocated_) return Status::Ok();
  // Chunked reservation; near a full disk fall back to exactly what this record needs.
  uint64_t want = std::max(end, allocated_ + options_.preallocate_bytes);
  want = std::min(want, std::max(end, options_.segment_max_bytes));
  int rc = ::fallocate(fd_, FALLOC_FL_KEEP_SIZE, static_cast<off_t>(allocated_),
                       static_cast<off_t>(want - allocated_));
  if (rc != 0 && (errno == ENOSPC || errno == EDQUOT) && want > end) {
    want = end;
    rc = ::fallocate(fd_, FALLOC_FL_KEEP_SIZE, static_cast<off_t>(allocated_),
                     static_cast<off_t>(want - allocated_));
  }
  if (rc != 0 && errno == EOPNOTSUPP) return Status::Ok();  // file system without fallocate
  if (rc != 0) {
    return Fail(ErrnoStatus(errno, fmt::format("cannot reserve space in {}", segments_.back().file)));
  }
  allocated_ = want;
  return Status::Ok();
}

Status SegmentWriter::WriteAt(const uint8_t* data, uint64_t size, uint64_t offset) {
  uint64_t done = 0;
  while (done < size) {
    const ssize_t n = ::pwrite(fd_, data + done, size - done, static_cast<off_t>(offset + done));
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) {
      return Fail(ErrnoStatus(errno, fmt::format("cannot write {} at offset {}",
                                                 segments_.back().file, offset + done)));
    }
    if (n == 0) return Fail(ErrnoStatus(ENOSPC, "short write to " + segments_.back().file));
    done += static_cast<uint64_t>(n);
  }
  return Status::Ok();
}

Status SegmentWriter::Write(const RecordMeta& meta_in, RecordBuffer& buffer) {
  if (!failure_.ok()) return failure_;
  if (closed_) return Status(StatusCode::kFailedPrecondition, "segment writer is closed");
  if (meta_in.frame.camera_id != camera_id_ || meta_in.payload_size() > buffer.payload_capacity()) {
    return Status(StatusCode::kInvalidArgument,
                  fmt::format("frame of camera {} with {} bytes given to the writer of camera {} "
                              "(buffer {} bytes)", meta_in.frame.camera_id, meta_in.payload_size(),
                              camera_id_, buffer.payload_capacity()));
  }
  RecordMeta meta = meta_in;
  meta.frame.camera_uri.clear();
  meta.payload_crc32c = Crc32c(buffer.payload(), meta.payload_size());
  const uint64_t record_size = RecordSizeFor(meta.payload_size());
  EncodeRecordHeader(meta, buffer.data());
  const uint64_t used = kRecordHeaderSize + meta.payload_size();
  std::memset(buffer.data() + used, 0, record_size - used);

  if (offset_ + record_size > options_.segment_max_bytes && offset_ > kSegmentHeaderSize) {
    if (Status s = CloseSegment(); !s.ok()) return s;
    if (Status s = OpenSegment(segments_.back().number + 1); !s.ok()) return s;
  }
  if (Status s = Reserve(offset_ + record_size); !s.ok()) return s;
  if (Status s = WriteAt(buffer.data(), record_size, offset_); !s.ok()) return s;
  frames_.push_back(FrameLocation{meta, segments_.back().number, offset_});
  offset_ += record_size;
  segments_.back().frames++;
  segments_.back().bytes = offset_;
  frames_written_.store(frames_.size());
  bytes_written_.fetch_add(record_size);
  const int64_t now = MonotonicNs();
  if (static_cast<double>(now - last_sync_ns_) >= options_.sync_interval_s * 1e9) return Sync();
  return Status::Ok();
}

Status SegmentWriter::Append(const RecordMeta& meta, std::span<const uint8_t> payload) {
  if (!scratch_ || scratch_->payload_capacity() < payload.size()) {
    scratch_ = std::make_unique<RecordBuffer>(payload.size());
  }
  std::memcpy(scratch_->payload(), payload.data(), payload.size());
  RecordMeta with_size = meta;
  with_size.frame.bytes_used = payload.size();
  return Write(with_size, *scratch_);
}

Status SegmentWriter::Sync() {
  // After a disk-full or write error the records before it are still synced; after a failed
  // sync nothing is.
  if (sync_failed_ || fd_ < 0) return failure_;
  if (::fdatasync(fd_) != 0) {
    sync_failed_ = true;
    // Never retried: after a failed fsync the kernel may have dropped the dirty pages, so the
    // frames since the last good sync are not known to be on disk.
    const int err = errno;
    frames_.resize(durable_frames_.load());
    frames_written_.store(frames_.size());
    return Fail(ErrnoStatus(err, "fdatasync failed on " + segments_.back().file +
                                     "; frames since the last sync are not indexed"));
  }
  durable_frames_.store(frames_.size());
  last_sync_ns_ = MonotonicNs();
  return failure_;
}

Status SegmentWriter::CloseSegment() {
  if (fd_ < 0) return Status::Ok();
  Status status = Sync();
  // Releases the space reserved past the last record: growing by one byte and shrinking again
  // makes the file system free the blocks beyond the new size, fallocated ones included.
  if (::ftruncate(fd_, static_cast<off_t>(offset_ + 1)) != 0 ||
      ::ftruncate(fd_, static_cast<off_t>(offset_)) != 0) {
    FOOTSCAN_LOG_WARN("capture", "cannot trim {}: {}", segments_.back().file, std::strerror(errno));
  } else if (!sync_failed_ && ::fsync(fd_) != 0) {
    sync_failed_ = true;
    status = Fail(ErrnoStatus(errno, "fsync after trimming failed on " + segments_.back().file));
  }
  segments_.back().bytes = offset_;
  ::close(fd_);
  fd_ = -1;
  return status;
}

Status SegmentWriter::Close() {
  if (closed_) return failure_;
  closed_ = true;
  Status status = CloseSegment();
  return failure_.ok() ? status : failure_;
}

}  // namespace footscan
