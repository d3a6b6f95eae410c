#include "capture/segment_reader.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <fmt/format.h>

#include <cerrno>
#include <cstring>

#include "capture/crc32c.h"

namespace footscan {

std::string SegmentProblem::ToString() const {
  return fmt::format("{}: offset {}: {} ({} bytes)", file, offset, what, length);
}

Expected<SegmentFile> SegmentFile::Open(const std::filesystem::path& path, std::string display) {
  SegmentFile file;
  file.display_ = std::move(display);
  file.fd_ = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (file.fd_ < 0) {
    return Status(errno == ENOENT ? StatusCode::kNotFound : StatusCode::kIoError,
                  fmt::format("cannot open {}: {}", path.string(), std::strerror(errno)));
  }
  struct stat st {};
  if (::fstat(file.fd_, &st) != 0) {
    return Status(StatusCode::kIoError, fmt::format("cannot stat {}", path.string()));
  }
  file.size_ = static_cast<uint64_t>(st.st_size);
  std::vector<uint8_t> page(kSegmentHeaderSize);
  if (file.size_ < kSegmentHeaderSize) {
    return Status(StatusCode::kDataLoss,
                  fmt::format("{}: offset 0: file of {} bytes is shorter than a segment header",
                              file.display_, file.size_));
  }
  if (Status s = file.ReadExact(page.data(), page.size(), 0); !s.ok()) return s;
  Expected<SegmentHeader> header = DecodeSegmentHeader(page.data());
  if (!header) {
    return Status(StatusCode::kDataLoss,
                  fmt::format("{}: offset 0: {}", file.display_, header.status().message()));
  }
  file.header_ = *header;
  return file;
}

SegmentFile::SegmentFile(SegmentFile&& other) noexcept
    : fd_(std::exchange(other.fd_, -1)),
      size_(other.size_),
      header_(std::move(other.header_)),
      display_(std::move(other.display_)) {}

SegmentFile& SegmentFile::operator=(SegmentFile&& other) noexcept {
  if (this != &other) {
    if (fd_ >= 0) ::close(fd_);
    fd_ = std::exchange(other.fd_, -1);
    size_ = other.size_;
    header_ = std::move(other.header_);
    display_ = std::move(other.display_);
  }
  return *this;
}

SegmentFile::~SegmentFile() {
  if (fd_ >= 0) ::close(fd_);
}

Status SegmentFile::ReadExact(uint8_t* out, uint64_t size, uint64_t offset) const {
  uint64_t done = 0;
  while (done < size) {
    const ssize_t n = ::pread(fd_, out + done, size - done, static_cast<off_t>(offset + done));
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) {
      return Status(StatusCode::kIoError, fmt::format("{}: offset {}: read failed: {}", display_,
                                                      offset + done, std::strerror(errno)));
    }
    if (n == 0) {
      return Status(StatusCode::kDataLoss,
                    fmt::format("{}: offset {}: file ends inside a record", display_, offset + done));
    }
    done += static_cast<uint64_t>(n);
  }
  return Status::Ok();
}

Expected<RecordMeta> SegmentFile::ReadHeader(uint64_t offset) const {
  uint8_t header[kRecordHeaderSize];
  if (Status s = ReadExact(header, sizeof(header), offset); !s.ok()) return s;
  Expected<RecordMeta> meta = DecodeRecordHeader(header);
  if (!meta) {
    return Status(StatusCode::kDataLoss,
                  fmt::format("{}: offset {}: {}", display_, offset, meta.status().message()));
  }
  return meta;
}

Expected<RecordMeta> SegmentFile::ReadRecord(uint64_t offset, std::vector<uint8_t>& payload,
                                            const RecordMeta* expected) const {
  Expected<RecordMeta> meta = ReadHeader(offset);
  if (!meta) return meta.status();
  if (expected != nullptr && !SameRecord(*meta, *expected)) {
    return Status(StatusCode::kDataLoss,
                  fmt::format("{}: offset {}: record (camera {}, sequence {}) does not match the "
                              "index (camera {}, sequence {})", display_, offset, meta->frame.camera_id,
                              meta->frame.sequence, expected->frame.camera_id,
                              expected->frame.sequence));
  }
  payload.resize(meta->payload_size());
  const uint64_t payload_offset = offset + kRecordHeaderSize;
  if (Status s = ReadExact(payload.data(), payload.size(), payload_offset); !s.ok()) return s;
  const uint32_t crc = Crc32c(payload.data(), payload.size());
  if (crc != meta->payload_crc32c) {
    return Status(StatusCode::kDataLoss,
                  fmt::format("{}: offset {}: payload checksum mismatch in frame {} of camera {} "
                              "(stored {:08x}, computed {:08x}; payload starts at offset {})",
                              display_, offset, meta->frame.sequence, meta->frame.camera_id,
                              meta->payload_crc32c, crc, payload_offset));
  }
  return meta;
}

Expected<Image> SegmentFile::ReadImageAt(uint64_t offset, const RecordMeta& expected) const {
  std::vector<uint8_t> payload;
  Expected<RecordMeta> meta = ReadRecord(offset, payload, &expected);
  if (!meta) return meta.status();
  Expected<ImageFormat> format = RecordImageFormat(meta->frame);
  if (!format) return format.status();
  Image image(*format);
  for (int y = 0; y < format->height; ++y) {
    std::memcpy(image.Row(y), payload.data() + static_cast<size_t>(y) * meta->frame.stride_bytes,
                format->MinStride());
  }
  return image;
}

Expected<SegmentScan> ScanSegment(const SegmentFile& file, bool verify_payload) {
  SegmentScan scan;
  scan.header = file.header();
  scan.file_size = file.size();
  scan.valid_end = kSegmentHeaderSize;
  std::vector<SegmentProblem> pending;  // problems not yet known to lie before a valid record
  std::vector<uint8_t> payload;
  uint64_t offset = kSegmentHeaderSize;
  const auto add_problem = [&](uint64_t at, uint64_t length, std::string what) {
    // Consecutive unreadable pages are one problem, not one per page.
    if (!pending.empty() && pending.back().offset + pending.back().length == at &&
        pending.back().what == what) {
      pending.back().length += length;
    } else {
      pending.push_back({file.display(), at, length, std::move(what)});
    }
  };
  while (offset + kRecordHeaderSize <= file.size()) {
    Expected<RecordMeta> header = file.ReadHeader(offset);
    if (!header) {
      if (header.status().code() == StatusCode::kIoError) return header.status();
      add_problem(offset, kRecordAlignment, "no valid record header");
      offset += kRecordAlignment;  // resynchronise on the next boundary
      continue;
    }
    const uint64_t record_size = RecordSizeFor(header->payload_size());
    if (offset + kRecordHeaderSize + header->payload_size() > file.size()) {
      add_problem(offset, file.size() - offset, "record cut short by the end of the file");
      offset = file.size();
      break;
    }
    if (verify_payload) {
      Expected<RecordMeta> full = file.ReadRecord(offset, payload, &*header);
      if (!full) {
        if (full.status().code() == StatusCode::kIoError) return full.status();
        add_problem(offset, record_size,
                    fmt::format("payload checksum mismatch in frame {} of camera {}",
                                header->frame.sequence, header->frame.camera_id));
        offset += record_size;
        continue;
      }
    }
    scan.damaged.insert(scan.damaged.end(), pending.begin(), pending.end());
    pending.clear();
    scan.records.push_back({*header, offset});
    offset += record_size;
    scan.valid_end = offset;
  }
  if (offset < file.size()) add_problem(offset, file.size() - offset, "bytes after the last record");
  scan.tail = std::move(pending);
  return scan;
}

}  // namespace footscan
