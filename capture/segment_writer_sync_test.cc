// The segment writer's throughput paths (docs/capture-throughput.md): the payload CRC computed
// while the frame is copied in (RecordBuffer::CopyPayload) and the periodic fdatasync on a
// helper thread (SegmentWriterOptions::background_sync), with the crash-safety rules they must
// keep: records read back with their checksums verified, frames become durable while writes go
// on, and a failed fdatasync is fatal for the stream, drops the frames since the last good sync
// from the index and is never retried.
//
// fdatasync is interposed in this test binary (the capture library is linked statically, so its
// calls resolve to the definition below), which makes it fail with EIO on demand.
#include <gtest/gtest.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <random>
#include <thread>
#include <utility>

#include "capture/crc32c.h"
#include "capture/segment_reader.h"
#include "capture/segment_writer.h"
#include "capture/session_test_util.h"

namespace {

std::atomic<bool> g_fail_syncs{false};      // every fdatasync fails with EIO while set
std::atomic<int> g_failed_syncs{0};         // calls that failed
std::atomic<int> g_syncs{0};                // calls that succeeded
std::atomic<int> g_syncs_off_thread{0};     // of them: on a thread other than g_test_thread
std::atomic<pid_t> g_test_thread{0};

}  // namespace

extern "C" int fdatasync(int fd) {
  if (g_fail_syncs.load()) {
    g_failed_syncs.fetch_add(1);
    errno = EIO;
    return -1;
  }
  const int rc = static_cast<int>(::syscall(SYS_fdatasync, fd));
  if (rc == 0) {
    g_syncs.fetch_add(1);
    if (static_cast<pid_t>(::syscall(SYS_gettid)) != g_test_thread.load()) {
      g_syncs_off_thread.fetch_add(1);
    }
  }
  return rc;
}

namespace footscan {
namespace {

constexpr int kWidth = 256;
constexpr int kHeight = 200;
constexpr camera_id_t kCamera = 7;

// Copies frame `sequence`'s pattern into `buffer` and writes it.
Status WritePattern(SegmentWriter& writer, RecordBuffer& buffer, frame_id_t sequence) {
  const std::vector<uint8_t> payload =
      testing::PatternPayload(kCamera, sequence, kWidth, kHeight, kWidth);
  buffer.CopyPayload(payload.data(), payload.size());
  return writer.Write(testing::PatternMeta(kCamera, sequence, kWidth, kHeight, kWidth), buffer);
}

class SegmentWriterSyncTest : public ::testing::Test {
 protected:
  void SetUp() override {
    g_fail_syncs.store(false);
    g_failed_syncs.store(0);
    g_syncs.store(0);
    g_syncs_off_thread.store(0);
    g_test_thread.store(static_cast<pid_t>(::syscall(SYS_gettid)));
  }
  void TearDown() override { g_fail_syncs.store(false); }
};

TEST_F(SegmentWriterSyncTest, CopyPayloadComputesTheCrcOfTheBytesCopied) {
  std::mt19937 rng(5);
  std::vector<uint8_t> bytes(300'000);
  for (uint8_t& b : bytes) b = static_cast<uint8_t>(rng());
  RecordBuffer buffer(bytes.size());
  // Piece boundaries (64 KiB) and sizes around them.
  for (size_t size : {size_t{0}, size_t{1}, size_t{65'535}, size_t{65'536}, size_t{65'537},
                      size_t{131'072}, bytes.size()}) {
    buffer.CopyPayload(bytes.data(), size);
    uint32_t crc = 0;
    ASSERT_TRUE(buffer.StoredCrc(size, &crc)) << size;
    EXPECT_EQ(crc, Crc32c(bytes.data(), size)) << size;
    EXPECT_EQ(std::memcmp(std::as_const(buffer).payload(), bytes.data(), size), 0) << size;
    EXPECT_FALSE(buffer.StoredCrc(size + 1, &crc)) << "a CRC is only known for its size";
  }
  (void)buffer.payload();  // writable access: the bytes may change
  uint32_t crc = 0;
  EXPECT_FALSE(buffer.StoredCrc(bytes.size(), &crc));
  EXPECT_THROW(buffer.CopyPayload(bytes.data(), bytes.size() + 1), std::length_error);
}

TEST_F(SegmentWriterSyncTest, CopiedRecordsReadBackWithTheirChecksums) {
  testing::TempDir dir("sync_crc");
  SegmentWriterOptions options;
  options.preallocate_bytes = 1 << 20;
  Expected<std::unique_ptr<SegmentWriter>> writer = SegmentWriter::Open(dir.path(), kCamera, "c", options);
  ASSERT_TRUE(writer) << writer.status().ToString();
  RecordBuffer buffer(kWidth * kHeight);
  for (frame_id_t f = 0; f < 20; ++f) ASSERT_TRUE(WritePattern(**writer, buffer, f).ok());
  // A payload changed after CopyPayload: the writer must checksum the bytes it writes.
  const std::vector<uint8_t> payload = testing::PatternPayload(kCamera, 20, kWidth, kHeight, kWidth);
  buffer.CopyPayload(payload.data(), payload.size());
  buffer.payload()[1234] ^= 0xFF;
  ASSERT_TRUE((*writer)->Write(testing::PatternMeta(kCamera, 20, kWidth, kHeight, kWidth), buffer).ok());
  ASSERT_TRUE((*writer)->Close().ok());

  Expected<SegmentFile> file = SegmentFile::Open(dir.path() / SegmentFileName(kCamera, 0), "seg");
  ASSERT_TRUE(file) << file.status().ToString();
  ASSERT_EQ((*writer)->frames().size(), 21u);
  std::vector<uint8_t> read;
  for (const FrameLocation& location : (*writer)->frames()) {
    Expected<RecordMeta> meta = file->ReadRecord(location.offset, read, &location.meta);
    ASSERT_TRUE(meta) << meta.status().ToString();
    std::vector<uint8_t> want =
        testing::PatternPayload(kCamera, meta->frame.sequence, kWidth, kHeight, kWidth);
    if (meta->frame.sequence == 20) want[1234] ^= 0xFF;
    ASSERT_EQ(read, want) << "frame " << meta->frame.sequence;
  }
}

TEST_F(SegmentWriterSyncTest, BackgroundSyncMakesFramesDurableWhileWritesGoOn) {
  testing::TempDir dir("sync_background");
  SegmentWriterOptions options;
  options.sync_interval_s = 0.002;
  options.preallocate_bytes = 1 << 20;
  options.segment_max_bytes = 2 << 20;  // roll-overs wait for the sync in flight
  Expected<std::unique_ptr<SegmentWriter>> writer = SegmentWriter::Open(dir.path(), kCamera, "c", options);
  ASSERT_TRUE(writer) << writer.status().ToString();
  RecordBuffer buffer(kWidth * kHeight);
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  frame_id_t f = 0;
  // Until several background syncs made frames durable (the test thread never syncs itself
  // before Close, except at the segment roll-overs).
  while ((g_syncs_off_thread.load() < 5 || f < 100) && std::chrono::steady_clock::now() < deadline) {
    ASSERT_TRUE(WritePattern(**writer, buffer, f++).ok());
    ASSERT_LE((*writer)->durable_frames(), (*writer)->frames_written());
    std::this_thread::sleep_for(std::chrono::microseconds(200));
  }
  EXPECT_GE(g_syncs_off_thread.load(), 5) << "the periodic syncs ran on the writing thread";
  EXPECT_GT((*writer)->durable_frames(), 0u);
  EXPECT_GT((*writer)->segments().size(), 1u);
  ASSERT_TRUE((*writer)->Close().ok());
  EXPECT_EQ((*writer)->durable_frames(), f);
  EXPECT_EQ((*writer)->frames().size(), f);
  for (size_t i = 0; i < (*writer)->frames().size(); ++i) {
    ASSERT_EQ((*writer)->frames()[i].meta.frame.sequence, i);
  }
}

// A failed fdatasync, in the background or inline: fatal for the stream, the frames since
// the last good sync leave the index, no later call syncs (or writes) again.
void ExpectFailedSyncIsFatal(const std::filesystem::path& folder, bool background) {
  SegmentWriterOptions options;
  options.background_sync = background;
  options.sync_interval_s = 0.001;
  options.preallocate_bytes = 1 << 20;
  Expected<std::unique_ptr<SegmentWriter>> writer = SegmentWriter::Open(folder, kCamera, "c", options);
  ASSERT_TRUE(writer) << writer.status().ToString();
  RecordBuffer buffer(kWidth * kHeight);
  frame_id_t f = 0;
  for (; f < 10; ++f) ASSERT_TRUE(WritePattern(**writer, buffer, f).ok());
  ASSERT_TRUE((*writer)->Sync().ok());
  ASSERT_EQ((*writer)->durable_frames(), 10u);

  g_fail_syncs.store(true);
  Status status;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  while (status.ok() && std::chrono::steady_clock::now() < deadline) {
    status = WritePattern(**writer, buffer, f++);
    std::this_thread::sleep_for(std::chrono::microseconds(300));
  }
  ASSERT_FALSE(status.ok()) << "no write reported the failed sync";
  EXPECT_EQ(status.code(), StatusCode::kIoError);
  EXPECT_NE(status.message().find("fdatasync failed on segments/cam007-0000.fsseg"),
            std::string::npos) << status.ToString();
  EXPECT_NE(status.message().find(std::strerror(EIO)), std::string::npos) << status.ToString();
  EXPECT_EQ((*writer)->frames().size(), 10u) << "frames after the last good sync stay indexed";
  EXPECT_EQ((*writer)->frames_written(), 10u);
  EXPECT_EQ((*writer)->durable_frames(), 10u);
  // Every later call fails the same way and never syncs again.
  const uint64_t bytes = (*writer)->bytes_written();
  EXPECT_EQ(WritePattern(**writer, buffer, f++).message(), status.message());
  EXPECT_EQ((*writer)->Sync().message(), status.message());
  EXPECT_EQ((*writer)->Close().message(), status.message());
  EXPECT_EQ((*writer)->bytes_written(), bytes);
  EXPECT_EQ(g_failed_syncs.load(), 1) << "a failed fdatasync was retried";
  g_fail_syncs.store(false);
}

TEST_F(SegmentWriterSyncTest, FailedBackgroundSyncIsFatalAndNeverRetried) {
  testing::TempDir dir("sync_fail_background");
  ExpectFailedSyncIsFatal(dir.path(), true);
}

TEST_F(SegmentWriterSyncTest, FailedInlineSyncIsFatalAndNeverRetried) {
  testing::TempDir dir("sync_fail_inline");
  ExpectFailedSyncIsFatal(dir.path(), false);
}

}  // namespace
}  // namespace footscan
