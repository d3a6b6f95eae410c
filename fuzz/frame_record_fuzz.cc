// Fuzz target: the record and segment headers of a segment file (capture/frame_record.h),
// decoded from memory with their CRCs fixed up (fuzz/crc_fixup.h). A header that decodes
// must encode back to an equal header.
#include <cstdint>
#include <cstdlib>
#include <vector>

#include "capture/frame_record.h"
#include "fuzz/crc_fixup.h"

using namespace footscan;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  std::vector<uint8_t> bytes(data, data + size);
  if (bytes.size() >= kRecordHeaderSize) {
    fuzz::FixRecordCrcs(bytes, 0);
    Expected<RecordMeta> meta = DecodeRecordHeader(bytes.data());
    if (meta) {
      (void)RecordImageFormat(meta->frame);
      Expected<RecordMeta> again = DecodeRecordHeader(EncodeRecordHeader(*meta).data());
      if (!again || !SameRecord(*meta, *again)) std::abort();
    }
  }
  bytes.assign(data, data + size);
  if (bytes.size() >= kSegmentHeaderSize) {
    fuzz::FixSegmentHeaderCrc(bytes);
    Expected<SegmentHeader> header = DecodeSegmentHeader(bytes.data());
    if (header) {
      std::vector<uint8_t> encoded(kSegmentHeaderSize);
      EncodeSegmentHeader(*header, encoded.data());
      Expected<SegmentHeader> again = DecodeSegmentHeader(encoded.data());
      if (!again || again->camera_id != header->camera_id ||
          again->segment_number != header->segment_number ||
          again->created_ns != header->created_ns || again->camera_name != header->camera_name) {
        std::abort();
      }
    }
  }
  return 0;
}
