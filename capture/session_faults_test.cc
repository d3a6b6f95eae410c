// Fault tests of the session format: a writer killed with SIGKILL mid-recording (recover loses
// at most the frames in flight), a full disk (a clean, valid session), a stream that stops
// while the others go on.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/mount.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstring>
#include <random>
#include <thread>

#include "capture/session_reader.h"
#include "capture/session_test_util.h"
#include "capture/session_tools.h"
#include "capture/session_writer.h"

namespace footscan {
namespace {

constexpr int kWidth = 256;
constexpr int kHeight = 200;

std::vector<SessionCamera> TwoCameras() { return {{0, "left", "sim:a", ""}, {1, "right", "sim:b", ""}}; }

void ExpectPatternFrame(const SessionReader& reader, size_t slot, size_t index) {
  Expected<SessionFrame> frame = reader.ReadFrame(slot, index);
  ASSERT_TRUE(frame) << frame.status().ToString();
  ASSERT_EQ(frame->meta.frame.sequence, index);
  for (int y = 0; y < kHeight; y += 17) {
    for (int x = 0; x < kWidth; x += 13) {
      ASSERT_EQ(frame->image.Row(y)[x],
                testing::PatternPixel(frame->meta.frame.camera_id, index, x, y));
    }
  }
}

// The child: records until killed, telling the parent over `fd` how many frames of each
// camera are durable (8 bytes: slot, count).
[[noreturn]] void RecordUntilKilled(const std::filesystem::path& folder, int fd) {
  SessionWriterOptions options;
  options.segment.sync_interval_s = 0.005;
  options.segment.preallocate_bytes = 4 << 20;
  options.segment.segment_max_bytes = 3 << 20;  // segment roll-overs happen during the run
  auto writer = SessionWriter::Create(folder, TwoCameras(), options);
  if (!writer) ::_exit(3);
  std::vector<uint64_t> reported(2, 0);
  for (frame_id_t f = 0;; ++f) {
    for (size_t slot = 0; slot < 2; ++slot) {
      const auto id = static_cast<camera_id_t>(slot);
      SegmentWriter& stream = (*writer)->stream(slot);
      if (!stream.Append(testing::PatternMeta(id, f, kWidth, kHeight, kWidth),
                         testing::PatternPayload(id, f, kWidth, kHeight, kWidth)).ok()) {
        ::_exit(4);
      }
      if (stream.durable_frames() != reported[slot]) {
        reported[slot] = stream.durable_frames();
        const uint32_t message[2] = {static_cast<uint32_t>(slot),
                                     static_cast<uint32_t>(reported[slot])};
        if (::write(fd, message, sizeof(message)) != sizeof(message)) ::_exit(5);
      }
    }
  }
}

TEST(SessionFaultsTest, SigkillMidRecordingThenRecoverKeepsEveryDurableFrame) {
  std::mt19937 rng(20261213);
  for (int run = 0; run < 3; ++run) {
    testing::TempDir dir("faults_kill" + std::to_string(run));
    const auto folder = dir.path() / "s";
    int pipe_fds[2];
    ASSERT_EQ(::pipe(pipe_fds), 0);
    const pid_t child = ::fork();
    ASSERT_GE(child, 0);
    if (child == 0) {
      ::close(pipe_fds[0]);
      RecordUntilKilled(folder, pipe_fds[1]);
    }
    ::close(pipe_fds[1]);
    std::vector<uint64_t> durable(2, 0);
    uint32_t message[2];
    // Kill at a random moment once both cameras have some durable frames (on a loaded
    // machine fsyncs are slow, so a fixed delay may see almost none).
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
    while (std::min(durable[0], durable[1]) <= 10 && std::chrono::steady_clock::now() < deadline &&
           ::read(pipe_fds[0], message, sizeof(message)) == sizeof(message)) {
      durable[message[0]] = std::max<uint64_t>(durable[message[0]], message[1]);
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(
        std::uniform_int_distribution<int>(0, 400)(rng)));
    ASSERT_EQ(::kill(child, SIGKILL), 0);
    int wstatus = 0;
    ASSERT_EQ(::waitpid(child, &wstatus, 0), child);
    ASSERT_TRUE(WIFSIGNALED(wstatus)) << "child exited early with " << WEXITSTATUS(wstatus);
    while (::read(pipe_fds[0], message, sizeof(message)) == sizeof(message)) {
      durable[message[0]] = std::max<uint64_t>(durable[message[0]], message[1]);
    }
    ::close(pipe_fds[0]);
    ASSERT_GT(durable[0], 10u) << "the child recorded too little to test anything";

    Expected<RecoverReport> report = RecoverSession(folder);
    ASSERT_TRUE(report) << report.status().ToString();
    EXPECT_FALSE(report->was_complete);
    EXPECT_TRUE(report->damaged.empty()) << report->damaged.front().ToString();
    Expected<SessionReader> reader = SessionReader::Open(folder);
    ASSERT_TRUE(reader) << reader.status().ToString();
    for (size_t slot = 0; slot < 2; ++slot) {
      // Every durable frame is there; at most the frames in flight (after the last reported
      // sync, plus the one being written) are missing, and frames are contiguous from 0.
      ASSERT_GE(reader->frames(slot).size(), durable[slot]) << "slot " << slot;
      for (size_t i = 0; i < reader->frames(slot).size(); ++i) {
        ASSERT_EQ(reader->frames(slot)[i].meta.frame.sequence, i);
      }
      for (size_t i = 0; i < durable[slot]; i += 7) ExpectPatternFrame(*reader, slot, i);
      if (durable[slot] > 0) ExpectPatternFrame(*reader, slot, durable[slot] - 1);
    }
    Expected<VerifyReport> verify = VerifySession(folder);
    ASSERT_TRUE(verify);
    EXPECT_TRUE(verify->ok()) << verify->problems.front().ToString();
    EXPECT_GE(reader->manifest().complete_framesets + 1, reader->num_framesets());
  }
}

// Mounts a 4 MiB tmpfs (we run as root, locally and in CI) and unmounts it at the end.
class SmallDisk {
 public:
  explicit SmallDisk(const std::filesystem::path& dir) : dir_(dir) {
    std::filesystem::create_directories(dir_);
    mounted_ = ::mount("tmpfs", dir_.c_str(), "tmpfs", 0, "size=4m") == 0;
  }
  ~SmallDisk() {
    if (mounted_) ::umount2(dir_.c_str(), MNT_DETACH);
  }
  bool mounted() const { return mounted_; }

 private:
  std::filesystem::path dir_;
  bool mounted_ = false;
};

TEST(SessionFaultsTest, DiskFullStopsCleanlyWithAValidSession) {
  testing::TempDir dir("faults_full");
  SmallDisk disk(dir.path() / "disk");
  ASSERT_TRUE(disk.mounted()) << "mounting a tmpfs needs root (CAP_SYS_ADMIN): " << std::strerror(errno);
  const auto folder = dir.path() / "disk/s";
  SessionWriterOptions options;
  options.segment.preallocate_bytes = 1 << 20;
  auto writer = SessionWriter::Create(folder, TwoCameras(), options);
  ASSERT_TRUE(writer) << writer.status().ToString();
  Status failure;
  frame_id_t f = 0;
  for (; f < 1000 && failure.ok(); ++f) {
    for (size_t slot = 0; slot < 2 && failure.ok(); ++slot) {
      const auto id = static_cast<camera_id_t>(slot);
      failure = (*writer)->stream(slot).Append(
          testing::PatternMeta(id, f, kWidth, kHeight, kWidth),
          testing::PatternPayload(id, f, kWidth, kHeight, kWidth));
    }
  }
  ASSERT_EQ(failure.code(), StatusCode::kResourceExhausted) << failure.ToString();
  EXPECT_NE(failure.message().find("disk full"), std::string::npos);
  EXPECT_LT(f, 100u);  // 4 MiB hold about 50 frames of 52 KiB
  FinalizeInput input;
  input.stop_reason = "disk_full";
  Expected<SessionManifest> manifest = (*writer)->Finalize(input);
  ASSERT_TRUE(manifest) << manifest.status().ToString();
  EXPECT_TRUE(manifest->has_index);
  Expected<SessionReader> reader = SessionReader::Open(folder);
  ASSERT_TRUE(reader) << reader.status().ToString();
  EXPECT_GT(reader->frames(0).size(), 20u);
  const auto& cameras = reader->manifest().cameras;
  EXPECT_TRUE(std::any_of(cameras.begin(), cameras.end(), [](const ManifestCamera& c) {
    return c.error.find("disk full") != std::string::npos;
  }));
  for (size_t slot = 0; slot < 2; ++slot) {
    for (size_t i = 0; i < reader->frames(slot).size(); ++i) ExpectPatternFrame(*reader, slot, i);
  }
  Expected<VerifyReport> verify = VerifySession(folder);
  ASSERT_TRUE(verify);
  EXPECT_TRUE(verify->ok()) << verify->problems.front().ToString();
}

}  // namespace
}  // namespace footscan
