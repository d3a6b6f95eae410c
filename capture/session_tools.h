// Offline operations on session folders, behind `footscan session verify|recover|export`:
//   VerifySession   re-reads every record of every segment (header and payload CRC-32C) and
//                   checks the index against the segments; reports each bad frame with its
//                   file and byte offset.
//   RecoverSession  rebuilds index and manifest of a session whose recorder died (SIGKILL,
//                   power loss): scans the segments, keeps every valid record, trims the
//                   partly written tail. Only frames in flight at the moment of death are lost.
//   ExportFramesets writes framesets as PNG/TIFF images, per frameset or as a COLMAP image
//                   folder (images/<camera>.png and image_list.txt).
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "capture/segment_reader.h"
#include "capture/session_layout.h"
#include "capture/session_reader.h"
#include "core/status.h"

namespace footscan {

struct VerifyReport {
  uint64_t frames_checked = 0;
  uint64_t bytes_checked = 0;
  std::vector<SegmentProblem> problems;  // damaged records, stray tails, index mismatches
  bool ok() const { return problems.empty(); }
};

Expected<VerifyReport> VerifySession(const std::filesystem::path& folder);

struct RecoverReport {
  bool was_complete = false;           // the session already had a manifest
  std::vector<uint64_t> frames;        // per camera slot, frames recovered
  uint64_t framesets = 0;
  uint64_t complete_framesets = 0;
  uint64_t bytes_trimmed = 0;          // partly written tails cut off
  std::vector<SegmentProblem> damaged; // damaged records skipped (before valid ones)
  std::vector<SegmentProblem> trimmed; // tails cut off (frames in flight)
};

// `force`: rebuild index and manifest even if the session has a manifest.
Expected<RecoverReport> RecoverSession(const std::filesystem::path& folder, bool force = false);

struct ExportOptions {
  std::filesystem::path output;   // created if missing
  std::vector<size_t> framesets;  // frameset indices; empty = all
  std::string image_format = "png";  // "png" or "tiff"
  bool colmap = false;  // COLMAP image folder: images/<camera>.<ext> for one frameset,
                        // images/<camera>/<frameset>.<ext> for several; plus image_list.txt
};

struct ExportSummary {
  uint64_t framesets = 0;
  uint64_t images = 0;
  uint64_t missing_frames = 0;  // frames dropped at recording time (nothing to write)
  std::vector<std::string> files;  // relative to output, in writing order
};

Expected<ExportSummary> ExportFramesets(const SessionReader& session, const ExportOptions& options);

}  // namespace footscan
