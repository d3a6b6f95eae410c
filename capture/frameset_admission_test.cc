#include "capture/frameset_admission.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <deque>
#include <random>

namespace footscan {
namespace {

using Verdict = FramesetAdmission::Verdict;

TEST(FramesetAdmission, AdmitsWhileEveryCameraHasABufferAndReservesThem) {
  FramesetAdmission admission({2, 2, 2}, 16);
  EXPECT_EQ(admission.OnFrame(0, 0), Verdict::kTake);
  // Pulse 0 reserved a buffer of every camera at its first frame.
  EXPECT_EQ(admission.available(1), 1);
  EXPECT_EQ(admission.OnFrame(1, 0), Verdict::kTake);
  EXPECT_EQ(admission.OnFrame(0, 1), Verdict::kTake);
  EXPECT_EQ(admission.available(2), 0);
  // Camera 2 has not seen pulses 0 and 1 yet, but both are reserved for it; pulse 2 finds no
  // buffer anywhere and is refused for all three cameras.
  EXPECT_EQ(admission.OnFrame(0, 2), Verdict::kDropFrameset);
  EXPECT_EQ(admission.OnFrame(2, 0), Verdict::kTake);
  EXPECT_EQ(admission.OnFrame(2, 1), Verdict::kTake);
  EXPECT_EQ(admission.OnFrame(1, 1), Verdict::kTake);
  EXPECT_EQ(admission.OnFrame(1, 2), Verdict::kDropFrameset);
  EXPECT_EQ(admission.OnFrame(2, 2), Verdict::kDropFrameset);
  EXPECT_EQ(admission.framesets_refused(), 1u);
  for (size_t c = 0; c < 3; ++c) admission.OnBufferFreed(c);
  EXPECT_EQ(admission.OnFrame(2, 3), Verdict::kTake);
}

TEST(FramesetAdmission, AReservationWhoseFrameNeverComesIsReleasedAfterTheWindow) {
  FramesetAdmission admission({1, 1}, 4);
  EXPECT_EQ(admission.OnFrame(0, 0), Verdict::kTake);  // camera 1 loses its frame of pulse 0
  admission.OnBufferFreed(0);
  EXPECT_EQ(admission.OnFrame(0, 1), Verdict::kDropFrameset);  // camera 1's buffer is reserved
  EXPECT_EQ(admission.OnFrame(0, 5), Verdict::kTake);  // pulse 0 expired: reservation released
  EXPECT_EQ(admission.OnFrame(1, 5), Verdict::kTake);
}

TEST(FramesetAdmission, ALostCameraNoLongerBlocksTheOthers) {
  FramesetAdmission admission({1, 1}, 16);
  EXPECT_EQ(admission.OnFrame(0, 0), Verdict::kTake);
  EXPECT_EQ(admission.OnFrame(1, 0), Verdict::kTake);
  admission.OnBufferFreed(0);
  admission.OnCameraLost(1);  // camera 1 holds its buffer forever
  EXPECT_EQ(admission.OnFrame(0, 1), Verdict::kTake);
}

TEST(FramesetAdmission, FramesWithoutPulseIdsShareTheBudget) {
  FramesetAdmission admission({2, 2}, 16);
  EXPECT_TRUE(admission.TakeUncoordinated(0));
  EXPECT_EQ(admission.OnFrame(1, 0), Verdict::kTake);
  EXPECT_FALSE(admission.TakeUncoordinated(0));  // one taken, one reserved for pulse 0
  EXPECT_EQ(admission.OnFrame(0, 0), Verdict::kTake);
}

// A slow writer (frees fewer buffers than the cameras fill) with cameras delivering each pulse
// in a random order: a camera never takes a buffer it does not have, and every pulse is either
// kept by all cameras or dropped by all (no incomplete frameset from the recorder's drops).
TEST(FramesetAdmission, UnderASlowDiskFramesetsAreKeptOrDroppedWhole) {
  constexpr size_t kCameras = 12, kBuffers = 8;
  FramesetAdmission admission(std::vector<size_t>(kCameras, kBuffers), 32);
  std::vector<int64_t> free(kCameras, kBuffers);
  std::vector<std::deque<int>> queued(kCameras);
  std::mt19937 random(7);
  size_t kept = 0, dropped = 0;
  for (pulse_id_t pulse = 0; pulse < 2000; ++pulse) {
    std::vector<size_t> order(kCameras);
    for (size_t c = 0; c < kCameras; ++c) order[c] = c;
    std::shuffle(order.begin(), order.end(), random);
    size_t takes = 0;
    for (size_t c : order) {
      if (admission.OnFrame(c, pulse) == Verdict::kTake) {
        ASSERT_GT(free[c], 0) << "camera " << c << " pulse " << pulse;
        --free[c];
        queued[c].push_back(1);
        ++takes;
      }
    }
    ASSERT_TRUE(takes == 0 || takes == kCameras) << "pulse " << pulse << ": " << takes;
    (takes == kCameras ? kept : dropped) += 1;
    // The disk writes 70 % of the offered frames, camera by camera.
    for (size_t c = 0; c < kCameras; ++c) {
      if (!queued[c].empty() && random() % 10 < 7) {
        queued[c].pop_front();
        ++free[c];
        admission.OnBufferFreed(c);
      }
    }
  }
  EXPECT_GT(kept, 1200u);  // about 70 % of 2000 pulses survive, each whole
  EXPECT_GT(dropped, 300u);
  EXPECT_EQ(admission.framesets_refused(), dropped);
}

}  // namespace
}  // namespace footscan
