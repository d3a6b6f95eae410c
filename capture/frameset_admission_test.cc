#include "capture/frameset_admission.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <deque>
#include <random>

namespace footscan {
namespace {

using Verdict = FramesetAdmission::Verdict;

TEST(FramesetAdmission, AdmitsWhileEveryQueueIsBelowItsHighWaterMark) {
  FramesetAdmission admission({4, 4, 4}, 16);
  ASSERT_EQ(admission.high_water(0), 3u);  // a quarter of the buffers is headroom
  for (pulse_id_t pulse = 0; pulse < 4; ++pulse) {
    for (size_t c = 0; c < 3; ++c) EXPECT_EQ(admission.OnFrame(c, pulse), Verdict::kTake);
  }
  // Four buffers in use everywhere: pulse 4 is refused for every camera.
  for (size_t c = 0; c < 3; ++c) EXPECT_EQ(admission.OnFrame(c, 4), Verdict::kDropFrameset);
  EXPECT_EQ(admission.framesets_refused(), 1u);
  // The writer frees one buffer of each camera: back at the mark, pulse 5 is admitted.
  for (size_t c = 0; c < 3; ++c) admission.OnBufferFreed(c);
  for (size_t c = 0; c < 3; ++c) EXPECT_EQ(admission.OnFrame(c, 5), Verdict::kTake);
  EXPECT_EQ(admission.in_use(0), 4u);
}

TEST(FramesetAdmission, ACameraThatIsOnlyLateBlocksNothing) {
  FramesetAdmission admission({4, 4}, 64);
  // Camera 1's frames of pulses 0..19 arrive late (acquisition lag); camera 0's are written.
  for (pulse_id_t pulse = 0; pulse < 20; ++pulse) {
    EXPECT_EQ(admission.OnFrame(0, pulse), Verdict::kTake) << pulse;
    admission.OnBufferFreed(0);
  }
  for (pulse_id_t pulse = 0; pulse < 20; ++pulse) {
    EXPECT_EQ(admission.OnFrame(1, pulse), Verdict::kTake) << pulse;
    admission.OnBufferFreed(1);
  }
  EXPECT_EQ(admission.framesets_refused(), 0u);
}

TEST(FramesetAdmission, AFollowerWithoutABufferDropsItsFrameAlone) {
  FramesetAdmission admission({2, 2}, 16);
  EXPECT_EQ(admission.OnFrame(0, 0), Verdict::kTake);  // admitted: everyone at or below 1
  EXPECT_TRUE(admission.TakeUncoordinated(1));
  EXPECT_TRUE(admission.TakeUncoordinated(1));  // camera 1 now has no free buffer
  EXPECT_EQ(admission.OnFrame(1, 0), Verdict::kDropFrame);
  EXPECT_FALSE(admission.TakeUncoordinated(1));
}

TEST(FramesetAdmission, ALostCameraNoLongerBlocksTheOthers) {
  FramesetAdmission admission({1, 1}, 16);
  EXPECT_EQ(admission.OnFrame(0, 0), Verdict::kTake);
  EXPECT_EQ(admission.OnFrame(1, 0), Verdict::kTake);
  admission.OnBufferFreed(0);
  EXPECT_EQ(admission.OnFrame(0, 1), Verdict::kDropFrameset);  // camera 1's queue is full
  admission.OnCameraLost(1);                                   // and never drains
  EXPECT_EQ(admission.OnFrame(0, 2), Verdict::kTake);
}

TEST(FramesetAdmission, ADecisionIsRememberedForTheWindow) {
  FramesetAdmission admission({1, 1}, 4);
  EXPECT_EQ(admission.OnFrame(0, 0), Verdict::kTake);
  EXPECT_EQ(admission.OnFrame(0, 1), Verdict::kDropFrameset);
  admission.OnBufferFreed(0);
  EXPECT_EQ(admission.OnFrame(1, 1), Verdict::kDropFrameset);  // follows the refusal
  EXPECT_EQ(admission.OnFrame(1, 0), Verdict::kTake);          // follows the admission
}

// A slow disk (it writes 70 % of what 12 cameras offer) with each pulse's frames arriving in a
// random order and up to 3 pulses late per camera: a camera never takes a buffer it does not
// have, and almost every pulse is kept whole or dropped whole.
TEST(FramesetAdmission, UnderASlowDiskFramesetsAreKeptOrDroppedWhole) {
  constexpr size_t kCameras = 12, kBuffers = 16, kPulses = 3000;
  FramesetAdmission admission(std::vector<size_t>(kCameras, kBuffers), 32);
  std::vector<size_t> in_use(kCameras, 0);
  std::vector<size_t> takes(kPulses, 0);
  std::mt19937 random(7);
  std::vector<std::deque<pulse_id_t>> late(kCameras);  // frames a camera delivers later
  auto deliver = [&](size_t c, pulse_id_t pulse) {
    if (admission.OnFrame(c, pulse) == Verdict::kTake) {
      ASSERT_LT(in_use[c], kBuffers) << "camera " << c << " pulse " << pulse;
      ++in_use[c];
      ++takes[pulse];
    }
  };
  for (pulse_id_t pulse = 0; pulse < kPulses; ++pulse) {
    for (size_t c = 0; c < kCameras; ++c) {
      late[c].push_back(pulse);
      const size_t lag = random() % 4;  // this camera's acquisition is 0-3 pulses behind
      while (late[c].size() > lag) {
        deliver(c, late[c].front());
        late[c].pop_front();
      }
    }
    for (size_t c = 0; c < kCameras; ++c) {
      if (in_use[c] > 0 && random() % 10 < 7) {
        --in_use[c];
        admission.OnBufferFreed(c);
      }
    }
  }
  size_t whole = 0, dropped = 0, partial = 0;
  for (pulse_id_t pulse = 0; pulse + 4 < kPulses; ++pulse) {
    (takes[pulse] == kCameras ? whole : takes[pulse] == 0 ? dropped : partial) += 1;
  }
  EXPECT_GT(whole, 1800u);   // about 70 % of the pulses, each whole
  EXPECT_GT(dropped, 600u);
  EXPECT_LE(partial, 30u);   // at most 1 % of the pulses lose a view
}

}  // namespace
}  // namespace footscan
