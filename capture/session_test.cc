// Session round trip: write, finalize, read back framesets, verify, detect corruption, rebuild
// a lost index, export images.
#include <gtest/gtest.h>

#include <cstring>
#include <fstream>
#include <nlohmann/json.hpp>

#include "capture/crc32c.h"
#include "capture/session_reader.h"
#include "capture/session_test_util.h"
#include "capture/session_tools.h"
#include "capture/session_writer.h"
#include "core/file_util.h"
#include "core/image.h"

namespace footscan {
namespace {

constexpr int kWidth = 40;
constexpr int kHeight = 30;
constexpr size_t kStride = 48;

std::vector<SessionCamera> Cameras(int n) {
  std::vector<SessionCamera> cameras;
  for (int i = 0; i < n; ++i) {
    cameras.push_back({static_cast<camera_id_t>(10 + i), "cam" + std::to_string(i),
                       "sim:cam" + std::to_string(i), i < 2 ? "top" : "under_glass"});
  }
  return cameras;
}

// Writes `frames` frames per camera; camera slot `skip_slot` misses frame `skip_frame`.
void WriteSession(const std::filesystem::path& folder, int cameras, int frames,
                  int skip_slot = -1, int skip_frame = -1,
                  SessionWriterOptions options = SessionWriterOptions()) {
  options.segment.preallocate_bytes = 1 << 20;
  auto writer = SessionWriter::Create(folder, Cameras(cameras), options, {{"version", 1}});
  ASSERT_TRUE(writer) << writer.status().ToString();
  for (int f = 0; f < frames; ++f) {
    for (int slot = 0; slot < cameras; ++slot) {
      if (slot == skip_slot && f == skip_frame) continue;
      const camera_id_t id = 10 + slot;
      const RecordMeta meta = testing::PatternMeta(id, f, kWidth, kHeight, kStride);
      ASSERT_TRUE((*writer)->stream(slot).Append(
          meta, testing::PatternPayload(id, f, kWidth, kHeight, kStride)).ok());
    }
  }
  FinalizeInput input;
  input.stop_reason = "frame_count";
  Expected<SessionManifest> manifest = (*writer)->Finalize(input);
  ASSERT_TRUE(manifest) << manifest.status().ToString();
}

void ExpectPattern(const SessionFrame& frame) {
  ASSERT_EQ(frame.image.width(), kWidth);
  ASSERT_EQ(frame.image.height(), kHeight);
  for (int y = 0; y < kHeight; ++y) {
    for (int x = 0; x < kWidth; ++x) {
      ASSERT_EQ(frame.image.Row(y)[x],
                testing::PatternPixel(frame.meta.frame.camera_id, frame.meta.frame.sequence, x, y))
          << "x " << x << " y " << y;
    }
  }
}

TEST(SessionTest, FramesetsReadBackWithExactPixelsAndMetadata) {
  testing::TempDir dir("session_roundtrip");
  const auto folder = dir.path() / "s";
  WriteSession(folder, 3, 12, /*skip_slot=*/1, /*skip_frame=*/5);
  Expected<SessionReader> reader = SessionReader::Open(folder);
  ASSERT_TRUE(reader) << reader.status().ToString();
  EXPECT_FALSE(reader->index_rebuilt());
  ASSERT_EQ(reader->num_cameras(), 3u);
  EXPECT_EQ(reader->cameras()[2].role, "under_glass");
  ASSERT_EQ(reader->num_framesets(), 12u);
  EXPECT_EQ(reader->manifest().complete_framesets, 11u);
  EXPECT_EQ(reader->manifest().grouping_used, "pulse_id");
  EXPECT_EQ(reader->manifest().cameras[1].sequence_gaps, 1u);
  for (size_t i = 0; i < reader->num_framesets(); ++i) {
    Expected<Frameset> set = reader->ReadFrameset(i);
    ASSERT_TRUE(set) << set.status().ToString();
    EXPECT_EQ(set->pulse_id, i);
    for (size_t slot = 0; slot < 3; ++slot) {
      if (slot == 1 && i == 5) {
        EXPECT_FALSE(set->frames[slot].has_value());
        continue;
      }
      ASSERT_TRUE(set->frames[slot].has_value());
      EXPECT_EQ(set->frames[slot]->meta.frame.sequence, i);
      EXPECT_EQ(set->frames[slot]->meta.frame.camera_uri, "sim:cam" + std::to_string(slot));
      ExpectPattern(*set->frames[slot]);
    }
  }
  // Frames are 16.67 ms apart; 0.1 s is frameset 6, 0.108 s rounds to 6, 0.109 s to 7.
  EXPECT_EQ(*reader->FindFrameset(0.1), 6u);
  EXPECT_EQ(*reader->FindFrameset(0.108), 6u);
  EXPECT_EQ(*reader->FindFrameset(0.109), 7u);
  EXPECT_EQ(*reader->FindFrameset(-5.0), 0u);
  EXPECT_EQ(*reader->FindFrameset(100.0), 11u);
  EXPECT_NEAR(reader->FramesetTime(3), 3 * 0.016666667, 1e-6);
  Expected<VerifyReport> verify = VerifySession(folder);
  ASSERT_TRUE(verify);
  EXPECT_TRUE(verify->ok()) << verify->problems.front().ToString();
  EXPECT_EQ(verify->frames_checked, 35u);
}

TEST(SessionTest, ManySegmentsAreFollowed) {
  testing::TempDir dir("session_segments");
  SessionWriterOptions options;
  options.segment.segment_max_bytes = 6 * 4096;  // header + 5 records per segment
  WriteSession(dir.path() / "s", 1, 23, -1, -1, options);
  Expected<SessionReader> reader = SessionReader::Open(dir.path() / "s");
  ASSERT_TRUE(reader) << reader.status().ToString();
  EXPECT_EQ(reader->manifest().cameras[0].segments.size(), 5u);
  ASSERT_EQ(reader->num_framesets(), 23u);
  Expected<SessionFrame> last = reader->ReadFrame(0, 22);
  ASSERT_TRUE(last) << last.status().ToString();
  ExpectPattern(*last);
  EXPECT_TRUE(VerifySession(dir.path() / "s")->ok());
}

TEST(SessionTest, AFlippedPayloadByteIsReportedWithFileAndOffset) {
  testing::TempDir dir("session_flip");
  const auto folder = dir.path() / "s";
  WriteSession(folder, 2, 6);
  // Frame 3 of camera 11 sits at 4096 + 3 * 4096; flip a byte inside its payload.
  const auto segment = folder / "segments/cam011-0000.fsseg";
  const uint64_t record_offset = 4096 + 3 * 4096;
  {
    std::fstream f(segment, std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(static_cast<std::streamoff>(record_offset + 128 + 500));
    char c;
    f.read(&c, 1);
    c ^= 0x04;
    f.seekp(static_cast<std::streamoff>(record_offset + 128 + 500));
    f.write(&c, 1);
  }
  Expected<SessionReader> reader = SessionReader::Open(folder);
  ASSERT_TRUE(reader);
  Expected<Frameset> bad = reader->ReadFrameset(3);
  ASSERT_FALSE(bad);
  EXPECT_EQ(bad.status().code(), StatusCode::kDataLoss);
  EXPECT_NE(bad.status().message().find("segments/cam011-0000.fsseg: offset 16384"),
            std::string::npos) << bad.status().message();
  EXPECT_NE(bad.status().message().find("payload checksum mismatch"), std::string::npos);
  EXPECT_TRUE(reader->ReadFrameset(2));
  EXPECT_TRUE(reader->ReadFrameset(4));

  Expected<VerifyReport> verify = VerifySession(folder);
  ASSERT_TRUE(verify);
  ASSERT_EQ(verify->problems.size(), 1u);
  EXPECT_EQ(verify->problems[0].file, "segments/cam011-0000.fsseg");
  EXPECT_EQ(verify->problems[0].offset, record_offset);
  EXPECT_EQ(verify->frames_checked, 11u);
}

TEST(SessionTest, ALostIndexIsRebuiltByScanning) {
  testing::TempDir dir("session_noindex");
  const auto folder = dir.path() / "s";
  WriteSession(folder, 2, 5, 0, 2);
  {
    std::ofstream f(folder / kIndexFile, std::ios::binary | std::ios::in | std::ios::out);
    f.seekp(40);
    f.put('\x7f');
  }
  Expected<SessionReader> reader = SessionReader::Open(folder);
  ASSERT_TRUE(reader) << reader.status().ToString();
  EXPECT_TRUE(reader->index_rebuilt());
  ASSERT_EQ(reader->num_framesets(), 5u);
  EXPECT_FALSE(reader->ReadFrameset(2)->frames[0].has_value());
  ExpectPattern(*reader->ReadFrameset(4)->frames[1]);
}

TEST(SessionTest, AnUnfinishedSessionAsksForRecovery) {
  testing::TempDir dir("session_unfinished");
  const auto folder = dir.path() / "s";
  {
    auto writer = SessionWriter::Create(folder, Cameras(1), SessionWriterOptions());
    ASSERT_TRUE(writer);
    ASSERT_TRUE((*writer)->stream(0).Append(testing::PatternMeta(10, 0, kWidth, kHeight, kStride),
                                            testing::PatternPayload(10, 0, kWidth, kHeight, kStride))
                    .ok());
  }  // destroyed without Finalize()
  Expected<SessionReader> reader = SessionReader::Open(folder);
  ASSERT_FALSE(reader);
  EXPECT_EQ(reader.status().code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(reader.status().message().find("footscan session recover"), std::string::npos);
  Expected<RecoverReport> recovered = RecoverSession(folder);
  ASSERT_TRUE(recovered) << recovered.status().ToString();
  EXPECT_EQ(recovered->frames, std::vector<uint64_t>{1});
  ASSERT_TRUE(SessionReader::Open(folder));
  EXPECT_EQ(SessionReader::Open(folder)->manifest().state, "recovered");
}

TEST(SessionTest, CreateRefusesAFolderInUseAndDuplicateCameras) {
  testing::TempDir dir("session_refuse");
  WriteSession(dir.path() / "s", 1, 1);
  auto again = SessionWriter::Create(dir.path() / "s", Cameras(1), SessionWriterOptions());
  ASSERT_FALSE(again);
  EXPECT_EQ(again.status().code(), StatusCode::kAlreadyExists);
  auto cameras = Cameras(2);
  cameras[1].name = cameras[0].name;
  auto duplicate = SessionWriter::Create(dir.path() / "t", cameras, SessionWriterOptions());
  ASSERT_FALSE(duplicate);
  EXPECT_EQ(duplicate.status().code(), StatusCode::kInvalidArgument);
}

// Fuzz findings (now in fuzz/corpus/session_json_fuzz and session_index_fuzz): sizes and
// paths from the manifest and the index are checked before they are used.
void EditManifestSegment(const std::filesystem::path& folder, const std::string& key,
                         const nlohmann::json& value) {
  nlohmann::json manifest = nlohmann::json::parse(ReadFileToString(folder / kManifestFile));
  manifest["cameras"][0]["segments"][0][key] = value;
  std::ofstream(folder / kManifestFile) << manifest.dump();
}

TEST(SessionTest, AHugeSegmentNumberIsRejectedNotAllocated) {
  for (const uint64_t number : {uint64_t{4294967295u}, uint64_t{300000000u}}) {
    testing::TempDir dir("session_segment_number");
    const auto folder = dir.path() / "s";
    WriteSession(folder, 2, 3);
    EditManifestSegment(folder, "number", number);
    Expected<SessionReader> reader = SessionReader::Open(folder);
    ASSERT_FALSE(reader);
    EXPECT_NE(reader.status().message().find("segment number " + std::to_string(number)),
              std::string::npos)
        << reader.status().ToString();
  }
}

TEST(SessionTest, ASegmentPathOutsideTheSessionIsRejected) {
  for (const std::string file : {"/etc/hostname", "../s2/cam.seg", "segments/../../x"}) {
    testing::TempDir dir("session_segment_path");
    const auto folder = dir.path() / "s";
    WriteSession(folder, 2, 3);
    EditManifestSegment(folder, "file", file);
    Expected<SessionReader> reader = SessionReader::Open(folder);
    ASSERT_FALSE(reader) << file;
    EXPECT_NE(reader.status().message().find("must be a relative path inside the session folder"),
              std::string::npos)
        << reader.status().ToString();
  }
}

TEST(SessionTest, AnIndexClaimingMoreCamerasThanItHoldsIsRejected) {
  const std::filesystem::path finding = std::filesystem::path(FOOTSCAN_SOURCE_DIR) /
                                        "fuzz/corpus/session_index_fuzz/oom-camera-count";
  // The fuzz target fixes the trailing CRC-32C up before reading; so does the test.
  std::string data = ReadFileToString(finding);
  ASSERT_GT(data.size(), 4u);
  const uint32_t crc = Crc32c(data.data(), data.size() - 4);
  std::memcpy(data.data() + data.size() - 4, &crc, 4);
  testing::TempDir dir("session_index_finding");
  WriteFileAtomic(dir.path() / "index.bin", data);
  Expected<SessionIndex> index = ReadSessionIndex(dir.path() / "index.bin");
  ASSERT_FALSE(index);
  EXPECT_NE(index.status().message().find("exceeds what the file holds"), std::string::npos)
      << index.status().ToString();
}

TEST(SessionTest, ExportWritesImagesAndAColmapFolder) {
  testing::TempDir dir("session_export");
  WriteSession(dir.path() / "s", 2, 3, 1, 2);
  Expected<SessionReader> reader = SessionReader::Open(dir.path() / "s");
  ASSERT_TRUE(reader);
  ExportOptions all;
  all.output = dir.path() / "all";
  all.image_format = "tiff";
  Expected<ExportSummary> summary = ExportFramesets(*reader, all);
  ASSERT_TRUE(summary) << summary.status().ToString();
  EXPECT_EQ(summary->images, 5u);
  EXPECT_EQ(summary->missing_frames, 1u);
  const Image tiff = ReadImage(dir.path() / "all/000001/cam1.tiff");
  ASSERT_EQ(tiff.width(), kWidth);
  EXPECT_EQ(tiff.Row(7)[9], testing::PatternPixel(11, 1, 9, 7));

  ExportOptions colmap;
  colmap.output = dir.path() / "colmap";
  colmap.colmap = true;
  colmap.framesets = {1};
  ASSERT_TRUE(ExportFramesets(*reader, colmap));
  const Image png = ReadImage(dir.path() / "colmap/images/cam0.png");
  EXPECT_EQ(png.Row(3)[4], testing::PatternPixel(10, 1, 4, 3));
  std::ifstream list(dir.path() / "colmap/image_list.txt");
  std::string a, b;
  list >> a >> b;
  EXPECT_EQ(a, "cam0.png");
  EXPECT_EQ(b, "cam1.png");

  colmap.output = dir.path() / "colmap_many";
  colmap.framesets = {0, 1};
  ASSERT_TRUE(ExportFramesets(*reader, colmap));
  EXPECT_TRUE(std::filesystem::exists(dir.path() / "colmap_many/images/cam1/000001.png"));
}

}  // namespace
}  // namespace footscan
