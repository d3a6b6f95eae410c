// Fuzz target: index.fsidx (capture/session_index.h), checksums fixed up (fuzz/crc_fixup.h).
// The input is read alone, then as the index of a real session (fuzz/session_template.h)
// opened with SessionReader, whose every frameset and payload is read: the index's frame
// references must be checked against the segments.
#include <cstdint>
#include <cstdlib>
#include <vector>

#include "capture/session_reader.h"
#include "fuzz/crc_fixup.h"
#include "fuzz/fuzz_util.h"
#include "fuzz/session_template.h"

using namespace footscan;

namespace {
const std::filesystem::path& Session() {
  static const std::filesystem::path folder = [] {
    std::filesystem::path p = fuzz::ScratchDir() / "session";
    if (!fuzz::WriteTemplateSession(p).ok()) std::abort();
    return p;
  }();
  return folder;
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  std::vector<uint8_t> bytes(data, data + size);
  fuzz::FixEmbeddedRecordHeaders(bytes);
  fuzz::FixTrailerCrc(bytes);
  const std::filesystem::path index_file = Session() / kIndexFile;
  fuzz::WriteBytes(index_file, bytes);
  (void)ReadSessionIndex(index_file);
  Expected<SessionReader> reader = SessionReader::Open(Session());
  if (!reader) return 0;
  for (size_t i = 0; i < reader->num_framesets(); ++i) (void)reader->ReadFrameset(i);
  for (size_t slot = 0; slot < reader->num_cameras(); ++slot) {
    for (size_t k = 0; k < reader->frames(slot).size(); ++k) (void)reader->ReadPayload(slot, k);
  }
  (void)reader->FindFrameset(0.01);
  return 0;
}
