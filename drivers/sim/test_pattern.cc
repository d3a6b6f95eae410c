// The test-pattern frame source of the sim backend (see sim_backend.h for the pattern).
#include <cstring>

#include "drivers/sim/sim_backend.h"

namespace footscan {
namespace {

constexpr int kSquareSize = 32;      // pixels
constexpr int kSquareStep = 4;       // pixels per frame
constexpr int kSequenceBytes = 8;    // first-row pixels that encode the sequence

class TestPatternSource final : public SimFrameSource {
 public:
  Status Render(const SimFrameRequest& request, const ImageView& out) override {
    if (out.empty() || out.channels() != 1) {
      return Status(StatusCode::kInvalidArgument,
                    "test pattern: needs a non-empty 1-channel image");
    }
    const int square_x = static_cast<int>((request.sequence * kSquareStep) % 1024);
    const int square_y = static_cast<int>((request.sequence * kSquareStep / 2) % 512);
    const bool wide = out.format().sample == SampleType::kU16;
    for (int y = 0; y < out.height(); ++y) {
      const int sy = y + request.roi.y;
      const bool in_square_row = sy >= square_y && sy < square_y + kSquareSize;
      if (wide) {
        uint16_t* row = out.RowAs<uint16_t>(y);
        for (int x = 0; x < out.width(); ++x) {
          const int sx = x + request.roi.x;
          const bool in_square = in_square_row && sx >= square_x && sx < square_x + kSquareSize;
          row[x] = in_square ? 0xFFFF
                             : static_cast<uint16_t>(((sx + sy + request.sequence) & 0xFF) << 8);
        }
      } else {
        uint8_t* row = out.Row(y);
        const uint8_t base = static_cast<uint8_t>(sy + request.sequence);
        for (int x = 0; x < out.width(); ++x) {
          const int sx = x + request.roi.x;
          const bool in_square = in_square_row && sx >= square_x && sx < square_x + kSquareSize;
          row[x] = in_square ? 255 : static_cast<uint8_t>(base + sx);
        }
      }
    }
    for (int i = 0; i < kSequenceBytes && i < out.width(); ++i) {
      const uint8_t byte = static_cast<uint8_t>(request.sequence >> (8 * i));
      if (wide) {
        out.RowAs<uint16_t>(0)[i] = byte;
      } else {
        out.Row(0)[i] = byte;
      }
    }
    return Status::Ok();
  }
};

}  // namespace

std::shared_ptr<SimFrameSource> CreateTestPatternSource() {
  return std::make_shared<TestPatternSource>();
}

uint64_t DecodeTestPatternSequence(const ImageView& image) {
  uint64_t sequence = 0;
  if (image.empty()) return 0;
  const bool wide = image.format().sample == SampleType::kU16;
  for (int i = 0; i < kSequenceBytes && i < image.width(); ++i) {
    const uint64_t byte = wide ? (image.RowAs<uint16_t>(0)[i] & 0xFF) : image.Row(0)[i];
    sequence |= byte << (8 * i);
  }
  return sequence;
}

}  // namespace footscan
