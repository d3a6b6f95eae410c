#include "capture/session_reader.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include "core/logging.h"

namespace footscan {
namespace {
// 1 GiB segments: a million of them is a petabyte per camera.
constexpr uint64_t kMaxSegmentsPerCamera = 1u << 20;
}  // namespace


SessionReader::SessionReader(SessionReader&&) noexcept = default;
SessionReader& SessionReader::operator=(SessionReader&&) noexcept = default;
SessionReader::~SessionReader() = default;

Expected<SessionReader> SessionReader::Open(const std::filesystem::path& folder) {
  SessionReader reader;
  reader.folder_ = folder;
  Expected<SessionManifest> manifest = ReadManifest(folder);
  if (!manifest) {
    if (manifest.status().code() == StatusCode::kNotFound) {
      return Status(StatusCode::kFailedPrecondition,
                    fmt::format("{} has no {}: the recording did not finish (crash, kill or power "
                                "loss); run `footscan session recover {}`", folder.string(),
                                kManifestFile, folder.string()));
    }
    return manifest.status();
  }
  reader.manifest_ = std::move(*manifest);
  Expected<SessionDescription> description = ReadSessionDescription(folder);
  if (!description) return description.status();
  reader.description_ = std::move(*description);
  const size_t n = reader.description_.cameras.size();
  if (reader.manifest_.cameras.size() != n) {
    return Status(StatusCode::kDataLoss,
                  fmt::format("{}: manifest lists {} cameras, session.json {}", folder.string(),
                              reader.manifest_.cameras.size(), n));
  }
  reader.segments_.resize(n);
  for (size_t slot = 0; slot < n; ++slot) {
    for (const SegmentInfo& info : reader.manifest_.cameras[slot].segments) {
      // A segment is a plain file of the session folder with a bounded number: an absolute or
      // `..` path would read outside the session, a huge number would size the table.
      if (info.number >= kMaxSegmentsPerCamera) {
        return Status(StatusCode::kDataLoss,
                      fmt::format("{}: camera {} segment number {}: must be < {}",
                                  (folder / kManifestFile).string(), slot, info.number,
                                  kMaxSegmentsPerCamera));
      }
      const std::filesystem::path name(info.file);
      const bool escapes = std::any_of(name.begin(), name.end(),
                                       [](const std::filesystem::path& part) { return part == ".."; });
      if (name.empty() || name.is_absolute() || name.has_root_name() || escapes) {
        return Status(StatusCode::kDataLoss,
                      fmt::format("{}: camera {} segment file '{}': must be a relative path "
                                  "inside the session folder",
                                  (folder / kManifestFile).string(), slot, info.file));
      }
      Expected<SegmentFile> file = SegmentFile::Open(folder / info.file, info.file);
      if (!file) return file.status();
      auto& list = reader.segments_[slot];
      if (list.size() <= info.number) list.resize(info.number + 1);
      list[info.number] = std::make_unique<SegmentFile>(std::move(*file));
    }
  }
  Expected<SessionIndex> index = Status(StatusCode::kNotFound, "manifest lists no index");
  if (reader.manifest_.has_index) index = ReadSessionIndex(folder / kIndexFile);
  if (index && index->camera_ids.size() == n) {
    reader.index_ = std::move(*index);
    return reader;
  }
  FOOTSCAN_LOG_WARN("capture", "{}: {}; scanning the segments instead", folder.string(),
                    index ? "index does not match the cameras" : index.status().message());
  reader.index_rebuilt_ = true;
  reader.index_.frames.resize(n);
  std::vector<std::vector<RecordMeta>> metas(n);
  for (size_t slot = 0; slot < n; ++slot) {
    reader.index_.camera_ids.push_back(reader.description_.cameras[slot].id);
    for (size_t number = 0; number < reader.segments_[slot].size(); ++number) {
      if (!reader.segments_[slot][number]) continue;
      Expected<SegmentScan> scan = ScanSegment(*reader.segments_[slot][number], false);
      if (!scan) return scan.status();
      for (const ScannedRecord& r : scan->records) {
        reader.index_.frames[slot].push_back({r.meta, static_cast<uint32_t>(number), r.offset});
        metas[slot].push_back(r.meta);
      }
    }
  }
  reader.index_.framesets = AssembleFramesets(metas, reader.description_.grouping).framesets;
  return reader;
}

double SessionReader::FramesetTime(size_t i) const {
  const auto& sets = index_.framesets;
  return static_cast<double>(sets.at(i).time_ns - sets.front().time_ns) * 1e-9;
}

Expected<size_t> SessionReader::FindFrameset(double time_s) const {
  if (index_.framesets.empty()) {
    return Status(StatusCode::kNotFound, folder_.string() + " has no framesets");
  }
  const int64_t target = index_.framesets.front().time_ns + std::llround(time_s * 1e9);
  const auto& sets = index_.framesets;
  auto it = std::lower_bound(sets.begin(), sets.end(), target,
                             [](const FramesetEntry& s, int64_t t) { return s.time_ns < t; });
  if (it == sets.end()) return sets.size() - 1;
  size_t i = static_cast<size_t>(it - sets.begin());
  if (i > 0 && target - sets[i - 1].time_ns < it->time_ns - target) --i;
  return i;
}

Expected<const SegmentFile*> SessionReader::Segment(size_t slot, uint32_t number) const {
  if (slot >= segments_.size() || number >= segments_[slot].size() || !segments_[slot][number]) {
    return Status(StatusCode::kDataLoss,
                  fmt::format("{}: camera slot {} has no segment {} in the manifest",
                              folder_.string(), slot, number));
  }
  return segments_[slot][number].get();
}

Expected<SessionFrame> SessionReader::ReadFrame(size_t slot, size_t index) const {
  if (slot >= index_.frames.size() || index >= index_.frames[slot].size()) {
    return Status(StatusCode::kOutOfRange,
                  fmt::format("no frame {} of camera slot {}", index, slot));
  }
  const FrameLocation& location = index_.frames[slot][index];
  Expected<const SegmentFile*> segment = Segment(slot, location.segment);
  if (!segment) return segment.status();
  Expected<Image> image = (*segment)->ReadImageAt(location.offset, location.meta);
  if (!image) return image.status();
  SessionFrame frame{location.meta, std::move(*image)};
  frame.meta.frame.camera_uri = description_.cameras[slot].uri;
  return frame;
}

Expected<std::vector<uint8_t>> SessionReader::ReadPayload(size_t slot, size_t index) const {
  if (slot >= index_.frames.size() || index >= index_.frames[slot].size()) {
    return Status(StatusCode::kOutOfRange,
                  fmt::format("no frame {} of camera slot {}", index, slot));
  }
  const FrameLocation& location = index_.frames[slot][index];
  Expected<const SegmentFile*> segment = Segment(slot, location.segment);
  if (!segment) return segment.status();
  std::vector<uint8_t> payload;
  Expected<RecordMeta> meta = (*segment)->ReadRecord(location.offset, payload, &location.meta);
  if (!meta) return meta.status();
  return payload;
}

Expected<Frameset> SessionReader::ReadFrameset(size_t i) const {
  if (i >= index_.framesets.size()) {
    return Status(StatusCode::kOutOfRange,
                  fmt::format("frameset {} of {} in {}", i, index_.framesets.size(),
                              folder_.string()));
  }
  const FramesetEntry& entry = index_.framesets[i];
  Frameset set;
  set.id = entry.id;
  set.pulse_id = entry.pulse_id;
  set.time_s = FramesetTime(i);
  set.frames.resize(entry.frames.size());
  for (size_t slot = 0; slot < entry.frames.size(); ++slot) {
    if (entry.frames[slot] == kMissingFrame) continue;
    Expected<SessionFrame> frame = ReadFrame(slot, static_cast<size_t>(entry.frames[slot]));
    if (!frame) return frame.status();
    set.frames[slot] = std::move(*frame);
  }
  return set;
}

}  // namespace footscan
