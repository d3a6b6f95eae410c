#include "capture/session_tools.h"

#include <unistd.h>

#include <fmt/format.h>

#include <algorithm>
#include <map>
#include <regex>

#include "capture/session_writer.h"
#include "core/error.h"
#include "core/file_util.h"

namespace footscan {

namespace {

// segments/cam<id>-<n>.fsseg of the folder, per camera id, by segment number.
Expected<std::map<camera_id_t, std::map<uint32_t, std::string>>> ListSegments(
    const std::filesystem::path& folder) {
  std::map<camera_id_t, std::map<uint32_t, std::string>> result;
  const std::regex pattern(R"(cam(\d+)-(\d+)\.fsseg)");
  std::error_code ec;
  // A recorder killed between writing session.json and making segments/ recorded nothing:
  // the folder is made so that the recovered session is a valid empty one.
  if (!std::filesystem::exists(folder / "segments", ec) && !ec) {
    std::filesystem::create_directory(folder / "segments", ec);
  }
  std::filesystem::directory_iterator it(folder / "segments", ec);
  if (ec) {
    return Status(StatusCode::kNotFound, fmt::format("cannot list {}: {}",
                                                     (folder / "segments").string(), ec.message()));
  }
  for (const auto& entry : it) {
    std::smatch m;
    const std::string name = entry.path().filename().string();
    if (!std::regex_match(name, m, pattern)) continue;
    result[static_cast<camera_id_t>(std::stoul(m[1]))][static_cast<uint32_t>(std::stoul(m[2]))] =
        "segments/" + name;
  }
  return result;
}

}  // namespace

Expected<VerifyReport> VerifySession(const std::filesystem::path& folder) {
  Expected<SessionReader> reader = SessionReader::Open(folder);
  if (!reader) return reader.status();
  VerifyReport report;
  for (size_t slot = 0; slot < reader->num_cameras(); ++slot) {
    // Every record in the segments, by (segment, offset), to compare with the index.
    std::map<std::pair<uint32_t, uint64_t>, RecordMeta> found;
    for (const SegmentInfo& info : reader->manifest().cameras[slot].segments) {
      Expected<SegmentFile> file = SegmentFile::Open(folder / info.file, info.file);
      if (!file) {
        report.problems.push_back({info.file, 0, 0, file.status().message()});
        continue;
      }
      if (file->size() != info.bytes) {
        report.problems.push_back({info.file, file->size(), 0,
                                   fmt::format("file has {} bytes, manifest says {}", file->size(),
                                               info.bytes)});
      }
      Expected<SegmentScan> scan = ScanSegment(*file, true);
      if (!scan) return scan.status();
      report.problems.insert(report.problems.end(), scan->damaged.begin(), scan->damaged.end());
      report.problems.insert(report.problems.end(), scan->tail.begin(), scan->tail.end());
      for (const ScannedRecord& r : scan->records) {
        found.emplace(std::make_pair(info.number, r.offset), r.meta);
        report.bytes_checked += RecordSizeFor(r.meta.payload_size());
      }
    }
    for (const FrameLocation& f : reader->frames(slot)) {
      auto it = found.find({f.segment, f.offset});
      if (it == found.end() || !SameRecord(it->second, f.meta)) {
        const std::string file = SegmentFileName(reader->cameras()[slot].id, f.segment);
        // Damaged records are already listed; report only what the scan found but differs.
        if (it != found.end()) {
          report.problems.push_back({file, f.offset, 0, "record differs from the index entry"});
        } else if (std::none_of(report.problems.begin(), report.problems.end(),
                                [&](const SegmentProblem& p) {
                                  return p.file == file && p.offset == f.offset;
                                })) {
          report.problems.push_back({file, f.offset, 0, "indexed frame not found in segment"});
        }
        continue;
      }
      ++report.frames_checked;
    }
  }
  return report;
}

Expected<RecoverReport> RecoverSession(const std::filesystem::path& folder, bool force) {
  RecoverReport report;
  std::error_code ec;
  report.was_complete = std::filesystem::exists(folder / kManifestFile, ec);
  if (report.was_complete && !force) return report;
  Expected<SessionDescription> description = ReadSessionDescription(folder);
  if (!description) return description.status().WithContext("cannot recover " + folder.string());
  auto listing = ListSegments(folder);
  if (!listing) return listing.status();
  const size_t n = description->cameras.size();
  std::vector<std::vector<FrameLocation>> frames(n);
  std::vector<std::vector<SegmentInfo>> segments(n);
  for (size_t slot = 0; slot < n; ++slot) {
    const camera_id_t id = description->cameras[slot].id;
    for (const auto& [number, file_name] : (*listing)[id]) {
      Expected<SegmentFile> file = SegmentFile::Open(folder / file_name, file_name);
      if (!file) {
        // A segment killed before its header reached the disk holds no frames.
        report.trimmed.push_back({file_name, 0, 0, file.status().message()});
        continue;
      }
      Expected<SegmentScan> scan = ScanSegment(*file, true);
      if (!scan) return scan.status();
      report.damaged.insert(report.damaged.end(), scan->damaged.begin(), scan->damaged.end());
      report.trimmed.insert(report.trimmed.end(), scan->tail.begin(), scan->tail.end());
      if (scan->valid_end < scan->file_size) {
        if (::truncate((folder / file_name).c_str(), static_cast<off_t>(scan->valid_end)) != 0) {
          return Status(StatusCode::kIoError, fmt::format("cannot trim {}", file_name));
        }
        report.bytes_trimmed += scan->file_size - scan->valid_end;
      }
      for (const ScannedRecord& r : scan->records) frames[slot].push_back({r.meta, number, r.offset});
      segments[slot].push_back({file_name, number, scan->records.size(), scan->valid_end});
    }
    report.frames.push_back(frames[slot].size());
  }
  FinalizeInput input;
  input.state = "recovered";
  input.stop_reason = "recover";
  try {
    SyncDirectory(folder / "segments");
  } catch (const Error& e) {
    return Status(StatusCode::kIoError, e.what());
  }
  Expected<SessionManifest> manifest =
      FinalizeSessionFolder(folder, *description, frames, segments, input);
  if (!manifest) return manifest.status();
  report.framesets = manifest->framesets;
  report.complete_framesets = manifest->complete_framesets;
  return report;
}

Expected<ExportSummary> ExportFramesets(const SessionReader& session,
                                        const ExportOptions& options) {
  if (options.image_format != "png" && options.image_format != "tiff") {
    return Status(StatusCode::kInvalidArgument,
                  "ExportOptions::image_format = \"" + options.image_format +
                      "\": must be \"png\" or \"tiff\"");
  }
  std::vector<size_t> indices = options.framesets;
  if (indices.empty()) {
    for (size_t i = 0; i < session.num_framesets(); ++i) indices.push_back(i);
  }
  const bool single = indices.size() == 1;
  ExportSummary summary;
  std::string image_list;
  try {
    std::filesystem::create_directories(options.output);
    for (size_t i : indices) {
      Expected<Frameset> set = session.ReadFrameset(i);
      if (!set) return set.status();
      for (size_t slot = 0; slot < set->frames.size(); ++slot) {
        if (!set->frames[slot]) {
          ++summary.missing_frames;
          continue;
        }
        const std::string& camera = session.cameras()[slot].name;
        const std::string name =
            options.colmap ? (single ? fmt::format("{}.{}", camera, options.image_format)
                                     : fmt::format("{}/{:06}.{}", camera, i, options.image_format))
                           : fmt::format("{:06}/{}.{}", i, camera, options.image_format);
        const std::filesystem::path relative =
            options.colmap ? std::filesystem::path("images") / name : std::filesystem::path(name);
        std::filesystem::create_directories((options.output / relative).parent_path());
        WriteImage(options.output / relative, set->frames[slot]->image);
        summary.files.push_back(relative.string());
        image_list += name + "\n";
        ++summary.images;
      }
      ++summary.framesets;
    }
    if (options.colmap) WriteFileAtomic(options.output / "image_list.txt", image_list);
  } catch (const Error& e) {
    return Status(StatusCode::kIoError, e.what());
  } catch (const std::filesystem::filesystem_error& e) {
    return Status(StatusCode::kIoError, e.what());
  }
  return summary;
}

}  // namespace footscan
