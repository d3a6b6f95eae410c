// Fuzz target: a whole segment file (capture/segment_reader.h), checksums fixed up
// (fuzz/crc_fixup.h): open, scan with payload CRCs, read every record found (as an image when
// it has an image layout), and read a record header at every 4096-byte boundary.
#include <cstdint>
#include <vector>

#include "capture/segment_reader.h"
#include "fuzz/crc_fixup.h"
#include "fuzz/fuzz_util.h"

using namespace footscan;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  std::vector<uint8_t> bytes(data, data + size);
  fuzz::FixSegmentCrcs(bytes);
  const std::filesystem::path path = fuzz::ScratchDir() / "cam000-0000.fsseg";
  fuzz::WriteBytes(path, bytes);
  Expected<SegmentFile> file = SegmentFile::Open(path, "segments/cam000-0000.fsseg");
  if (!file) return 0;
  Expected<SegmentScan> scan = ScanSegment(*file, /*verify_payload=*/true);
  if (!scan) return 0;
  std::vector<uint8_t> payload;
  for (const ScannedRecord& record : scan->records) {
    (void)file->ReadRecord(record.offset, payload, &record.meta);
    if (RecordImageFormat(record.meta.frame)) (void)file->ReadImageAt(record.offset, record.meta);
  }
  for (uint64_t offset = 0; offset <= file->size() + kRecordAlignment; offset += kRecordAlignment) {
    (void)file->ReadHeader(offset);
  }
  return 0;
}
