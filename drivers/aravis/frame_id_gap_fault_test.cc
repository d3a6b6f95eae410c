// Frame-id gaps of a GigE Vision stream under packet loss (docs/reliability.md, F5): a real gap
// counts the frames lost, a 16-bit wrap is not a step back, and a jump larger than the stream
// could have lost (a bogus id) counts nothing instead of thousands of drops.
#include "drivers/aravis/frame_id_gap.h"

#include <gtest/gtest.h>

namespace footscan::aravis_internal {
namespace {

TEST(FrameIdGapFaultTest, CountsTheFramesBetweenTwoIds) {
  EXPECT_EQ(FrameIdGap(10, 11, 8), 0u);
  EXPECT_EQ(FrameIdGap(10, 12, 8), 1u);
  EXPECT_EQ(FrameIdGap(10, 19, 8), 8u);
  EXPECT_EQ(FrameIdGap(0, 1, 0), 0u);
}

TEST(FrameIdGapFaultTest, SixteenBitBlockIdsWrapPastZero) {
  EXPECT_EQ(FrameIdGap(65535, 1, 8), 0u);  // 0 is never used
  EXPECT_EQ(FrameIdGap(65534, 2, 8), 2u);  // 65535 and 1 lost
  EXPECT_EQ(FrameIdGap(65000, 3, 8), std::nullopt);  // 537 frames: more than possible
}

TEST(FrameIdGapFaultTest, ImplausibleJumpsAreNotLosses) {
  // The ASan run of the removed recorder test: 65409 "dropped frames" for 15 pulses.
  EXPECT_EQ(FrameIdGap(12, 65422, 3), std::nullopt);
  EXPECT_EQ(FrameIdGap(12, 17, 3), std::nullopt);  // 4 lost, but only 3 triggers pending
  EXPECT_EQ(FrameIdGap(12, 16, 3), 3u);
  EXPECT_EQ(FrameIdGap(12, 12, 3), std::nullopt);  // the same id again
  EXPECT_EQ(FrameIdGap(70000, 5, 3), std::nullopt);  // backwards beyond 16 bits
  EXPECT_EQ(FrameIdGap(5, 7, 0), std::nullopt);      // no trigger pending: nothing to lose
}

}  // namespace
}  // namespace footscan::aravis_internal
