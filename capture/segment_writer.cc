#include "capture/segment_writer.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <sys/uio.h>
#include <unistd.h>

#include <fmt/format.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <stdexcept>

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

// Records per pwritev (Linux' IOV_MAX is 1024).
constexpr size_t kMaxIovecs = 1024;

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

void RecordBuffer::CopyPayload(const void* source, uint64_t size) {
  if (size > payload_capacity_) {
    throw std::length_error(fmt::format("RecordBuffer::CopyPayload: {} bytes into a buffer of {}",
                                        size, payload_capacity_));
  }
  // 64 KiB pieces: each is checksummed from the L2 cache right after its copy, instead of a
  // second pass over the whole frame from memory in the writer thread.
  constexpr uint64_t kPiece = 64 << 10;
  uint8_t* out = data_.get() + kRecordHeaderSize;
  const auto* in = static_cast<const uint8_t*>(source);
  uint32_t crc = 0;
  for (uint64_t done = 0; done < size; done += kPiece) {
    const uint64_t n = std::min(kPiece, size - done);
    std::memcpy(out + done, in + done, n);
    crc = Crc32cExtend(crc, out + done, n);
  }
  crc_ = crc;
  crc_size_ = size;
}

bool RecordBuffer::StoredCrc(uint64_t size, uint32_t* crc) const {
  if (crc_size_ != size) return false;
  *crc = crc_;
  return true;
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

Status SegmentWriter::Write(const RecordMeta& meta, RecordBuffer& buffer) {
  RecordBuffer* one = &buffer;
  return WriteBatch(std::span<const RecordMeta>(&meta, 1), std::span<RecordBuffer* const>(&one, 1));
}

Status SegmentWriter::WriteBatch(std::span<const RecordMeta> records,
                                 std::span<RecordBuffer* const> buffers) {
  if (!failure_.ok()) return failure_;
  if (closed_) return Status(StatusCode::kFailedPrecondition, "segment writer is closed");
  if (Status s = CheckBackgroundSync(); !s.ok()) return s;
  if (records.size() != buffers.size()) {
    return Status(StatusCode::kInvalidArgument,
                  fmt::format("{} records with {} buffers", records.size(), buffers.size()));
  }
  for (size_t i = 0; i < records.size(); ++i) {
    const RecordMeta& m = records[i];
    if (m.frame.camera_id != camera_id_ || m.payload_size() > buffers[i]->payload_capacity()) {
      return Status(StatusCode::kInvalidArgument,
                    fmt::format("frame of camera {} with {} bytes given to the writer of camera {} "
                                "(buffer {} bytes)", m.frame.camera_id, m.payload_size(),
                                camera_id_, buffers[i]->payload_capacity()));
    }
  }
  size_t begin = 0;
  while (begin < records.size()) {
    // A run: the records that fit in the current segment, at most IOV_MAX of them.
    uint64_t end_offset = offset_;
    size_t end = begin;
    while (end < records.size() && end - begin < kMaxIovecs) {
      const uint64_t size = RecordSizeFor(records[end].payload_size());
      if (end_offset + size > options_.segment_max_bytes && end_offset > kSegmentHeaderSize) break;
      end_offset += size;
      ++end;
    }
    if (end == begin) {  // the next record starts a new segment
      if (Status s = CloseSegment(); !s.ok()) return s;
      if (Status s = OpenSegment(segments_.back().number + 1); !s.ok()) return s;
      continue;
    }
    auto [written, status] = WriteRun(records, buffers, begin, end);
    if (!status.ok()) return status;
    begin += written;
  }
  return MaybeSync();
}

std::pair<size_t, Status> SegmentWriter::WriteRun(std::span<const RecordMeta> records,
                                                  std::span<RecordBuffer* const> buffers,
                                                  size_t begin, size_t end) {
  // Headers (with the payload CRCs) and padding; space reserved record by record so that a
  // nearly full disk still takes every record that fits.
  std::vector<iovec> iov;
  std::vector<RecordMeta> metas;
  uint64_t run_bytes = 0;
  Status status;
  for (size_t i = begin; i < end; ++i) {
    RecordMeta meta = records[i];
    meta.frame.camera_uri.clear();
    RecordBuffer& buffer = *buffers[i];
    const RecordBuffer& filled = buffer;
    if (!filled.StoredCrc(meta.payload_size(), &meta.payload_crc32c)) {
      meta.payload_crc32c = Crc32c(filled.payload(), meta.payload_size());
    }
    const uint64_t record_size = RecordSizeFor(meta.payload_size());
    if (status = Reserve(offset_ + run_bytes + record_size); !status.ok()) break;
    EncodeRecordHeader(meta, buffer.data());
    const uint64_t used = kRecordHeaderSize + meta.payload_size();
    std::memset(buffer.data() + used, 0, record_size - used);
    iov.push_back(iovec{buffer.data(), record_size});
    metas.push_back(std::move(meta));
    run_bytes += record_size;
  }
  uint64_t done = 0;
  size_t k = 0;  // first iovec not completely written
  while (k < iov.size()) {
    const ssize_t n = ::pwritev(fd_, iov.data() + k, static_cast<int>(iov.size() - k),
                                static_cast<off_t>(offset_ + done));
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      const int err = n < 0 ? errno : ENOSPC;
      status = Fail(ErrnoStatus(err, fmt::format("cannot write {} at offset {}",
                                                 segments_.back().file, offset_ + done)));
      break;
    }
    done += static_cast<uint64_t>(n);
    for (auto left = static_cast<uint64_t>(n); left > 0 && k < iov.size();) {
      const uint64_t take = std::min<uint64_t>(left, iov[k].iov_len);
      iov[k].iov_base = static_cast<uint8_t*>(iov[k].iov_base) + take;
      iov[k].iov_len -= take;
      left -= take;
      if (iov[k].iov_len == 0) ++k;
    }
  }
  // Index the records that are completely on the disk (all of them unless it failed).
  uint64_t indexed = 0;
  size_t written = 0;
  for (const RecordMeta& meta : metas) {
    const uint64_t record_size = RecordSizeFor(meta.payload_size());
    if (indexed + record_size > done) break;
    Index(meta, record_size);
    indexed += record_size;
    ++written;
  }
  return {written, status};
}

void SegmentWriter::Index(const RecordMeta& meta, uint64_t record_size) {
  frames_.push_back(FrameLocation{meta, segments_.back().number, offset_});
  offset_ += record_size;
  segments_.back().frames++;
  segments_.back().bytes = offset_;
  frames_written_.store(frames_.size());
  bytes_written_.fetch_add(record_size);
}

Status SegmentWriter::MaybeSync() {
  if (Status s = CheckBackgroundSync(); !s.ok()) return s;
  const int64_t now = MonotonicNs();
  if (static_cast<double>(now - last_sync_ns_) < options_.sync_interval_s * 1e9) return Status::Ok();
  if (!options_.background_sync || options_.sync_interval_s <= 0.0) return Sync();
  RequestBackgroundSync();
  return Status::Ok();
}

void SegmentWriter::RequestBackgroundSync() {
  std::lock_guard<std::mutex> lock(sync_mutex_);
  if (sync_pending_) return;  // the next batch asks again once this one is done
  if (!sync_thread_.joinable()) sync_thread_ = std::thread([this] { SyncLoop(); });
  sync_pending_ = true;
  sync_fd_ = fd_;
  sync_frames_ = frames_.size();
  last_sync_ns_ = MonotonicNs();
  sync_cv_.notify_all();
}

// The sync thread: one fdatasync at a time, of the segment and frame count handed over. The
// file stays open meanwhile: CloseSegment() waits for it first.
void SegmentWriter::SyncLoop() {
  std::unique_lock<std::mutex> lock(sync_mutex_);
  for (;;) {
    sync_cv_.wait(lock, [&] { return sync_stop_ || sync_pending_; });
    if (!sync_pending_) return;  // stopped
    const int fd = sync_fd_;
    const uint64_t frames = sync_frames_;
    lock.unlock();
    const int rc = ::fdatasync(fd);
    const int err = rc == 0 ? 0 : errno;
    lock.lock();
    if (rc != 0) {
      sync_errno_ = err;
    } else if (sync_errno_ == 0) {
      durable_frames_.store(std::max(durable_frames_.load(), frames));
    }
    sync_pending_ = false;
    sync_cv_.notify_all();
  }
}

void SegmentWriter::WaitBackgroundSync() {
  std::unique_lock<std::mutex> lock(sync_mutex_);
  sync_cv_.wait(lock, [&] { return !sync_pending_; });
}

Status SegmentWriter::CheckBackgroundSync() {
  int err = 0;
  {
    std::lock_guard<std::mutex> lock(sync_mutex_);
    err = sync_errno_;
  }
  return err == 0 ? Status::Ok() : SyncFailed(err);
}

Status SegmentWriter::SyncFailed(int err) {
  if (sync_failed_) return failure_;
  sync_failed_ = true;
  // Never retried: after a failed fsync the kernel may have dropped the dirty pages, so the
  // frames since the last good sync are not known to be on disk.
  frames_.resize(durable_frames_.load());
  frames_written_.store(frames_.size());
  return Fail(ErrnoStatus(err, "fdatasync failed on " + segments_.back().file +
                                   "; frames since the last sync are not indexed"));
}

Status SegmentWriter::Append(const RecordMeta& meta, std::span<const uint8_t> payload) {
  if (!scratch_ || scratch_->payload_capacity() < payload.size()) {
    scratch_ = std::make_unique<RecordBuffer>(payload.size());
  }
  scratch_->CopyPayload(payload.data(), payload.size());
  RecordMeta with_size = meta;
  with_size.frame.bytes_used = payload.size();
  return Write(with_size, *scratch_);
}

Status SegmentWriter::Sync() {
  // After a disk-full or write error the records before it are still synced; after a failed
  // sync nothing is.
  WaitBackgroundSync();
  (void)CheckBackgroundSync();
  if (sync_failed_ || fd_ < 0) return failure_;
  if (::fdatasync(fd_) != 0) return SyncFailed(errno);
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
  {
    std::lock_guard<std::mutex> lock(sync_mutex_);
    sync_stop_ = true;
  }
  sync_cv_.notify_all();
  if (sync_thread_.joinable()) sync_thread_.join();
  return failure_.ok() ? status : failure_;
}

}  // namespace footscan
