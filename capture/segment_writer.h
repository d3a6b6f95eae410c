// Append-only writer of one camera's frame records into segment files
// (segments/cam<id>-<n>.fsseg, docs/formats.md). Space is reserved ahead with
// fallocate, records are written with O_DIRECT from 4096-aligned buffers when the file system
// allows it (one copy per frame: the caller fills a RecordBuffer's payload, the writer adds
// the header in front), and the file is fdatasync'ed every sync_interval_s.
//
// The periodic fdatasync runs on a helper thread of the writer (background_sync) so that the
// writes go on while it waits: an fdatasync that commits ext4's journal takes 5-50 ms on the
// project's disk, and the recorder's one writer thread used to spend up to half of its time in
// them with no data write in flight (docs/capture-throughput.md). The payload CRC can be
// computed while the caller copies the frame in (RecordBuffer::CopyPayload), so the writer
// thread does not read the payload again before the disk does.
//
// Durability: durable_frames() counts the frames covered by a successful fdatasync. A failed
// fdatasync is fatal for the stream: the frames written since the last good sync are dropped
// from the index (never reported as recorded) and every later call returns the failure.
// Disk full (ENOSPC) returns kResourceExhausted and also stops the stream; what was written
// before stays valid. One thread writes; the counters may be read from any thread.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <mutex>
#include <span>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "capture/frame_record.h"
#include "core/status.h"

namespace footscan {

struct SegmentWriterOptions {
  bool direct_io = true;                      // O_DIRECT if the file system supports it
  uint64_t segment_max_bytes = 4ull << 30;    // start a new segment past this size (> 8 KiB)
  uint64_t preallocate_bytes = 256ull << 20;  // fallocate ahead in chunks of this size (>= 0)
  double sync_interval_s = 0.5;               // fdatasync period (>= 0; 0 = every frame)
  bool background_sync = true;  // periodic fdatasync on a helper thread, writes go on meanwhile
                                // (with sync_interval_s > 0; false: inside Write)

  Status Check() const;
};

// A 4096-aligned buffer holding one record: header space, payload, padding. Reused per frame.
class RecordBuffer {
 public:
  explicit RecordBuffer(uint64_t payload_capacity);
  RecordBuffer(RecordBuffer&&) noexcept = default;
  RecordBuffer& operator=(RecordBuffer&&) noexcept = default;

  // Writable payload; forgets a CRC stored by CopyPayload (the caller may change the bytes).
  uint8_t* payload() {
    crc_size_ = kNoCrc;
    return data_.get() + kRecordHeaderSize;
  }
  const uint8_t* payload() const { return data_.get() + kRecordHeaderSize; }
  uint64_t payload_capacity() const { return payload_capacity_; }
  uint8_t* data() { return data_.get(); }

  // Copies `size` (<= payload_capacity()) bytes into the payload and computes their CRC-32C
  // on the way, in cache-sized pieces, so the writer need not read the payload again. The CRC
  // is kept until payload() is called for writing.
  void CopyPayload(const void* source, uint64_t size);
  // The CRC-32C of the first `size` payload bytes if CopyPayload computed it for that size.
  bool StoredCrc(uint64_t size, uint32_t* crc) const;

 private:
  static constexpr uint64_t kNoCrc = ~0ull;
  struct Free {
    void operator()(uint8_t* p) const;
  };
  std::unique_ptr<uint8_t, Free> data_;
  uint64_t payload_capacity_ = 0;
  uint64_t crc_size_ = kNoCrc;  // payload bytes crc_ covers
  uint32_t crc_ = 0;
};

// Where a written frame is: the index entry kept in memory until the session is finalized.
struct FrameLocation {
  RecordMeta meta;
  uint32_t segment = 0;  // segment number of the camera
  uint64_t offset = 0;   // byte offset of the record in that segment
};

struct SegmentInfo {
  std::string file;  // relative to the session folder
  uint32_t number = 0;
  uint64_t frames = 0;
  uint64_t bytes = 0;  // file size after closing
};

class SegmentWriter {
 public:
  // Creates <session>/segments/ if needed and opens segment 0 of the camera.
  static Expected<std::unique_ptr<SegmentWriter>> Open(const std::filesystem::path& session,
                                                       camera_id_t camera_id,
                                                       std::string camera_name,
                                                       const SegmentWriterOptions& options);
  ~SegmentWriter();
  SegmentWriter(const SegmentWriter&) = delete;
  SegmentWriter& operator=(const SegmentWriter&) = delete;

  // Writes the record whose payload the caller put in `buffer` (meta.payload_size bytes);
  // fills in the payload CRC and the header. `meta.camera_id` must be this writer's camera.
  Status Write(const RecordMeta& meta, RecordBuffer& buffer);
  // Writes several records back to back: records[i]'s payload is in *buffers[i]. Consecutive
  // records of one segment go to the disk in one pwritev (one system call and one extent
  // update for the batch instead of one per frame). Same checks and failure rules as Write();
  // on a failure the records before the failing one are written and indexed.
  Status WriteBatch(std::span<const RecordMeta> records, std::span<RecordBuffer* const> buffers);
  // Copies `payload` into an internal buffer and writes it (tests, simple callers).
  Status Append(const RecordMeta& meta, std::span<const uint8_t> payload);
  // fdatasync now (after the background one in flight, if any); advances durable_frames().
  Status Sync();
  // Syncs, trims the reserved tail and closes. Idempotent. Returns the stream's failure if any.
  Status Close();

  camera_id_t camera_id() const { return camera_id_; }
  const std::vector<FrameLocation>& frames() const { return frames_; }
  std::vector<SegmentInfo> segments() const { return segments_; }
  uint64_t frames_written() const { return frames_written_.load(); }
  uint64_t durable_frames() const { return durable_frames_.load(); }
  uint64_t bytes_written() const { return bytes_written_.load(); }
  const Status& failure() const { return failure_; }
  // Whether the current segment was opened with O_DIRECT.
  bool direct_io_active() const { return direct_active_; }

 private:
  SegmentWriter(std::filesystem::path session, camera_id_t camera_id, std::string camera_name,
                SegmentWriterOptions options);
  Status OpenSegment(uint32_t number);
  Status CloseSegment();
  Status Reserve(uint64_t end);
  Status WriteAt(const uint8_t* data, uint64_t size, uint64_t offset);
  // Writes records [begin, end) of the prepared batch at offset_; returns how many were
  // written completely and the failure, if any.
  std::pair<size_t, Status> WriteRun(std::span<const RecordMeta> records,
                                     std::span<RecordBuffer* const> buffers, size_t begin,
                                     size_t end);
  void Index(const RecordMeta& meta, uint64_t record_size);
  Status MaybeSync();
  Status Fail(Status status);
  // Background sync: hands the current segment to the sync thread (started on first use);
  // waits for the one in flight; turns a failure it reported into the stream's failure.
  void RequestBackgroundSync();
  void WaitBackgroundSync();
  Status CheckBackgroundSync();
  Status SyncFailed(int err);
  void SyncLoop();

  std::filesystem::path session_;
  camera_id_t camera_id_;
  std::string camera_name_;
  SegmentWriterOptions options_;
  int fd_ = -1;
  bool direct_active_ = false;
  uint64_t offset_ = 0;     // end of the last complete record in the current segment
  uint64_t allocated_ = 0;  // bytes reserved by fallocate in the current segment
  int64_t last_sync_ns_ = 0;
  std::vector<FrameLocation> frames_;
  std::vector<SegmentInfo> segments_;
  std::unique_ptr<RecordBuffer> scratch_;
  std::atomic<uint64_t> frames_written_{0};
  std::atomic<uint64_t> durable_frames_{0};
  std::atomic<uint64_t> bytes_written_{0};
  Status failure_;
  bool sync_failed_ = false;
  bool closed_ = false;

  // The sync thread's hand-over; guarded by sync_mutex_.
  std::thread sync_thread_;
  std::mutex sync_mutex_;
  std::condition_variable sync_cv_;
  bool sync_pending_ = false;  // requested or running
  bool sync_stop_ = false;
  int sync_fd_ = -1;           // the segment to sync
  uint64_t sync_frames_ = 0;   // frames written when the sync was requested: durable after it
  int sync_errno_ = 0;         // the failed sync's errno, for the writer thread
};

// "segments/cam003-0001.fsseg"
std::string SegmentFileName(camera_id_t camera_id, uint32_t segment_number);

}  // namespace footscan
