// Reading segment files: one record at a time (random access by offset, checksums verified)
// and whole-segment scans for verification and recovery. A scan validates every record
// header, optionally every payload CRC, and after a damaged record resynchronises on the next
// 4096-byte boundary, so one bad frame never hides the frames after it.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "capture/frame_record.h"
#include "core/image.h"
#include "core/status.h"

namespace footscan {

// An open segment file (read-only). Thread-safe: reads use pread.
class SegmentFile {
 public:
  // `display` names the file in messages ("segments/cam000-0000.fsseg").
  static Expected<SegmentFile> Open(const std::filesystem::path& path, std::string display);
  SegmentFile(SegmentFile&& other) noexcept;
  SegmentFile& operator=(SegmentFile&& other) noexcept;
  SegmentFile(const SegmentFile&) = delete;
  SegmentFile& operator=(const SegmentFile&) = delete;
  ~SegmentFile();

  const SegmentHeader& header() const { return header_; }
  uint64_t size() const { return size_; }
  const std::string& display() const { return display_; }

  // Reads and validates the record header at `offset` (header CRC only).
  Expected<RecordMeta> ReadHeader(uint64_t offset) const;
  // Reads the record at `offset`: header and payload CRCs checked, and if `expected` is given
  // the header must equal it. kDataLoss naming the file and offset otherwise.
  Expected<RecordMeta> ReadRecord(uint64_t offset, std::vector<uint8_t>& payload,
                                 const RecordMeta* expected = nullptr) const;
  // Same, decoded into an image (stride dropped, rows copied once).
  Expected<Image> ReadImageAt(uint64_t offset, const RecordMeta& expected) const;

 private:
  SegmentFile() = default;
  Status ReadExact(uint8_t* out, uint64_t size, uint64_t offset) const;

  int fd_ = -1;
  uint64_t size_ = 0;
  SegmentHeader header_;
  std::string display_;
};

struct ScannedRecord {
  RecordMeta meta;
  uint64_t offset = 0;
};

struct SegmentProblem {
  std::string file;
  uint64_t offset = 0;
  uint64_t length = 0;  // bytes affected
  std::string what;
  std::string ToString() const;  // "segments/cam000-0000.fsseg: offset 1314816: ... (N bytes)"
};

struct SegmentScan {
  SegmentHeader header;
  std::vector<ScannedRecord> records;   // valid records in file order
  std::vector<SegmentProblem> damaged;  // damaged records followed by a valid one
  std::vector<SegmentProblem> tail;     // damaged bytes after the last valid record
  uint64_t valid_end = 0;               // end of the last valid record
  uint64_t file_size = 0;
};

// Scans a segment. verify_payload: read every payload and check its CRC (slower).
Expected<SegmentScan> ScanSegment(const SegmentFile& file, bool verify_payload);

}  // namespace footscan
