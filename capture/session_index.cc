#include "capture/session_index.h"

#include <fmt/format.h>

#include <cstring>

#include "capture/crc32c.h"
#include "core/error.h"
#include "core/file_util.h"

namespace footscan {

namespace {

constexpr char kIndexMagic[8] = {'F', 'S', 'I', 'N', 'D', 'E', 'X', '1'};
constexpr uint32_t kIndexVersion = 1;
constexpr size_t kIndexHeaderSize = 32;
constexpr size_t kFrameEntrySize = kRecordHeaderSize + 16;

template <typename T>
void Append(std::string& out, T value) {
  out.append(reinterpret_cast<const char*>(&value), sizeof(T));
}

class Cursor {
 public:
  Cursor(const std::string& data, std::string file) : data_(data), file_(std::move(file)) {}
  template <typename T>
  bool Take(T& value) {
    if (pos_ + sizeof(T) > end_) return false;
    std::memcpy(&value, data_.data() + pos_, sizeof(T));
    pos_ += sizeof(T);
    return true;
  }
  const uint8_t* Bytes(size_t n) {
    if (pos_ + n > end_) return nullptr;
    const auto* p = reinterpret_cast<const uint8_t*>(data_.data() + pos_);
    pos_ += n;
    return p;
  }
  void SetEnd(size_t end) { end_ = end; }
  size_t pos() const { return pos_; }
  size_t remaining() const { return end_ > pos_ ? end_ - pos_ : 0; }
  Status Error(const std::string& what) const {
    return Status(StatusCode::kDataLoss,
                  fmt::format("{}: offset {}: {}", file_, pos_, what));
  }

 private:
  const std::string& data_;
  std::string file_;
  size_t pos_ = 0;
  size_t end_ = 0;
};

}  // namespace

Expected<uint32_t> WriteSessionIndex(const std::filesystem::path& file, const SessionIndex& index) {
  const size_t n = index.camera_ids.size();
  std::string out;
  out.append(kIndexMagic, sizeof(kIndexMagic));
  Append<uint32_t>(out, kIndexVersion);
  Append<uint32_t>(out, static_cast<uint32_t>(n));
  Append<uint64_t>(out, index.framesets.size());
  Append<uint64_t>(out, uint64_t{0});  // reserved
  for (size_t slot = 0; slot < n; ++slot) {
    Append<uint32_t>(out, index.camera_ids[slot]);
    Append<uint32_t>(out, uint32_t{0});
    Append<uint64_t>(out, index.frames[slot].size());
  }
  for (size_t slot = 0; slot < n; ++slot) {
    for (const FrameLocation& f : index.frames[slot]) {
      const RecordHeaderBytes header = EncodeRecordHeader(f.meta);
      out.append(reinterpret_cast<const char*>(header.data()), header.size());
      Append<uint32_t>(out, f.segment);
      Append<uint32_t>(out, uint32_t{0});
      Append<uint64_t>(out, f.offset);
    }
  }
  for (const FramesetEntry& set : index.framesets) {
    Append<uint64_t>(out, set.id);
    Append<uint64_t>(out, set.pulse_id);
    Append<int64_t>(out, set.time_ns);
    for (int64_t frame : set.frames) Append<int64_t>(out, frame);
  }
  const uint32_t crc = Crc32c(out.data(), out.size());
  Append<uint32_t>(out, crc);
  try {
    WriteFileAtomic(file, out);
  } catch (const IoError& e) {
    return Status(StatusCode::kIoError, e.what());
  }
  return crc;
}

Expected<SessionIndex> ReadSessionIndex(const std::filesystem::path& file) {
  std::string data;
  try {
    data = ReadFileToString(file);
  } catch (const IoError& e) {
    return Status(StatusCode::kNotFound, e.what());
  }
  Cursor in(data, file.string());
  if (data.size() < kIndexHeaderSize + 4) return in.Error("file too short for an index");
  uint32_t stored_crc;
  std::memcpy(&stored_crc, data.data() + data.size() - 4, 4);
  if (stored_crc != Crc32c(data.data(), data.size() - 4)) {
    return in.Error("index checksum mismatch (file damaged; run `footscan session recover`)");
  }
  in.SetEnd(data.size() - 4);
  const uint8_t* magic = in.Bytes(sizeof(kIndexMagic));
  if (std::memcmp(magic, kIndexMagic, sizeof(kIndexMagic)) != 0) return in.Error("no index magic");
  uint32_t version = 0, n = 0;
  uint64_t num_framesets = 0, reserved = 0;
  in.Take(version);
  in.Take(n);
  in.Take(num_framesets);
  in.Take(reserved);
  if (version != kIndexVersion) return in.Error(fmt::format("index version {}", version));
  // Sizes from the file are checked against what the file can hold before anything is
  // allocated from them (a camera entry is 16 bytes, a frame entry header + 16, a frameset
  // entry 24 + 8 per camera).
  if (n > in.remaining() / 16) {
    return in.Error(fmt::format("camera count {} exceeds what the file holds", n));
  }
  if (num_framesets > in.remaining() / (24 + 8 * static_cast<uint64_t>(n))) {
    return in.Error(fmt::format("frameset count {} exceeds what the file holds", num_framesets));
  }
  SessionIndex index;
  std::vector<uint64_t> counts(n);
  index.camera_ids.resize(n);
  index.frames.resize(n);
  for (uint32_t slot = 0; slot < n; ++slot) {
    uint32_t pad;
    if (!in.Take(index.camera_ids[slot]) || !in.Take(pad) || !in.Take(counts[slot])) {
      return in.Error("truncated camera table");
    }
  }
  for (uint32_t slot = 0; slot < n; ++slot) {
    for (uint64_t i = 0; i < counts[slot]; ++i) {
      const uint8_t* header = in.Bytes(kRecordHeaderSize);
      FrameLocation f;
      uint32_t pad;
      if (header == nullptr || !in.Take(f.segment) || !in.Take(pad) || !in.Take(f.offset)) {
        return in.Error("truncated frame table");
      }
      Expected<RecordMeta> meta = DecodeRecordHeader(header);
      if (!meta) return in.Error(meta.status().message());
      f.meta = *meta;
      index.frames[slot].push_back(f);
    }
  }
  for (uint64_t k = 0; k < num_framesets; ++k) {
    FramesetEntry set;
    if (!in.Take(set.id) || !in.Take(set.pulse_id) || !in.Take(set.time_ns)) {
      return in.Error("truncated frameset table");
    }
    set.frames.resize(n);
    for (uint32_t slot = 0; slot < n; ++slot) {
      if (!in.Take(set.frames[slot])) return in.Error("truncated frameset table");
      if (set.frames[slot] < kMissingFrame ||
          set.frames[slot] >= static_cast<int64_t>(counts[slot])) {
        return in.Error(fmt::format("frameset {} refers to frame {} of camera slot {} ({} frames)",
                                    set.id, set.frames[slot], slot, counts[slot]));
      }
    }
    index.framesets.push_back(std::move(set));
  }
  if (in.pos() != data.size() - 4) return in.Error("trailing bytes after the frameset table");
  return index;
}

}  // namespace footscan
