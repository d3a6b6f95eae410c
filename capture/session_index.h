// index.fsidx: the binary index of a finalized session (docs/formats.md, "Index").
// It lists every frame of every camera (a copy of its record header plus its segment and
// offset) and the framesets, so a reader opens a session without scanning the segments.
// The file ends with a CRC-32C of everything before it; a bad index is reported and the
// reader falls back to scanning.
#pragma once

#include <cstdint>
#include <filesystem>
#include <vector>

#include "capture/frameset_assembly.h"
#include "capture/segment_writer.h"
#include "core/status.h"

namespace footscan {

struct SessionIndex {
  std::vector<camera_id_t> camera_ids;                 // per slot
  std::vector<std::vector<FrameLocation>> frames;      // per slot, recording order
  std::vector<FramesetEntry> framesets;
};

// Writes atomically (temporary, fsync, rename); returns the file's CRC-32C trailer value.
Expected<uint32_t> WriteSessionIndex(const std::filesystem::path& file, const SessionIndex& index);
// Reads and validates (magic, version, CRC, every header's CRC, frame references in range).
Expected<SessionIndex> ReadSessionIndex(const std::filesystem::path& file);

}  // namespace footscan
