// Fuzz target: the JSON files of a session folder (capture/session_layout.h). The input is
// read as session.json, then as the manifest.json of a real session (fuzz/session_template.h)
// opened with SessionReader and read whole: the manifest's segment list (file names, numbers,
// sizes) must be checked before it is used.
#include <cstdint>
#include <cstdlib>

#include "capture/session_reader.h"
#include "fuzz/fuzz_util.h"
#include "fuzz/session_template.h"

using namespace footscan;

namespace {
const std::filesystem::path& Session() {
  static const std::filesystem::path folder = [] {
    std::filesystem::path p = fuzz::ScratchDir() / "session";
    if (!fuzz::WriteTemplateSession(p).ok()) std::abort();
    std::filesystem::create_directories(fuzz::ScratchDir() / "description");
    return p;
  }();
  return folder;
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::filesystem::path& session = Session();
  fuzz::WriteInput(data, size, "description/session.json");
  (void)ReadSessionDescription(fuzz::ScratchDir() / "description");
  fuzz::WriteInput(data, size, "session/manifest.json");
  Expected<SessionManifest> manifest = ReadManifest(session);
  if (manifest) (void)ManifestToJson(*manifest).dump();
  Expected<SessionReader> reader = SessionReader::Open(session);
  if (!reader) return 0;
  for (size_t i = 0; i < reader->num_framesets(); ++i) (void)reader->ReadFrameset(i);
  return 0;
}
