// End to end on the simulated lab rig (issue 8): a short rocking sequence (heel, mid-stance,
// forefoot) rendered with the simulator, written as a recorded session, reconstructed frame by
// frame (recon/reconstruct_session.h) and evaluated against the truth (sim/recon_eval.h).
// The subject has its closed shank (sim/subjects.h), so the truth and the render agree on the
// surface there is. Asserts the targets (accuracy median <= 0.3 mm, 95th percentile
// <= 1.0 mm; completeness >= 95 % overall, >= 90 % on the sole; the sole within 0.2 mm of z = 0
// where it touches the glass; watertightness, not met yet, at its measured level), that ignoring
// refraction puts the sole off by millimetres, resumability, per-frame failures and the CLI
// round trip.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <iostream>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "calib/rig_io.h"
#include "capture/session_test_util.h"
#include "capture/session_writer.h"
#include "core/error.h"
#include "core/json_io.h"
#include "core/mesh_io.h"
#include "recon/mesh_cleanup.h"
#include "recon/reconstruct_session.h"
#include "sim/contact_deformation.h"
#include "sim/ground_truth.h"
#include "sim/motions.h"
#include "sim/recon_eval.h"
#include "sim/render.h"
#include "sim/rig_layouts.h"
#include "sim/sim_record_scene.h"
#include "sim/subjects.h"
#include "tools/command_registry.h"

namespace footscan {
namespace {

namespace fs = std::filesystem;

// Rocking: the centre of mass over the heel at t = 0, mid-foot at 0.5 s, forefoot at 1 s.
constexpr double kFrameTimes[] = {0.0, 0.5, 1.0};
constexpr int kNumFrames = 3;
constexpr camera_id_t kExtraCamera = 99;  // a camera the rig has not calibrated

struct RenderedSequence {
  Rig rig;
  GroundTruth truth;
  std::vector<std::vector<Image>> images;  // [frameset][rig camera]
};

RenderedSequence RenderRocking() {
  // The lab rig with four projectors above, one between each two pods: the layout's default two
  // (over the toes and the heel) light the side walls edge-on, and the lower side walls then
  // carry no speckle and no depth (completeness 92.9 % instead of 99.0 %; docs/reconstruction.md).
  RigLayoutOptions layout_options;
  layout_options.above_projectors = 4;
  const RigLayout layout = MakeRigLayout(layout_options);
  const Subject subject = MakeSubject(SubjectOptions{});
  MotionOptions motion_options;
  motion_options.type = MotionType::kRocking;
  motion_options.frame_rate_hz = layout.rig.trigger.frame_rate_hz;
  RenderedSequence sequence;
  sequence.rig = layout.rig;
  sequence.truth.rig = layout.rig;
  sequence.truth.subject = MakeTruthSubject(subject);
  for (int f = 0; f < kNumFrames; ++f) {
    const MotionFrame motion = EvaluateMotion(motion_options, kFrameTimes[f]);
    const FootFrame foot = SimulateFootFrame(subject, motion);
    Scene scene;
    scene.meshes.push_back(MakeFootSceneMesh(subject, foot));
    scene.projectors = layout.projectors;
    RenderOptions render_options;
    render_options.samples_per_axis = 1;
    render_options.frame_index = static_cast<uint64_t>(f);
    render_options.ground_truth = false;
    FramesetRender render = RenderFrameset(scene, layout.rig, render_options);
    std::vector<Image> images;
    for (CameraRender& camera : render.cameras) images.push_back(std::move(camera.image));
    sequence.images.push_back(std::move(images));
    sequence.truth.framesets.push_back(
        MakeTruthFrameset(static_cast<frameset_id_t>(f), motion, foot, subject.subdivision->fine_faces));
  }
  return sequence;
}

// One frame of a session: which camera, which pulse, which pixels.
struct SessionFrameSpec {
  size_t slot;
  frame_id_t pulse;
  cv::Mat pixels;
};

// Writes a session of the given cameras and frames (each camera's frames in pulse order).
void WriteSession(const fs::path& folder, const std::vector<SessionCamera>& cameras,
                  const std::vector<SessionFrameSpec>& frames) {
  SessionWriterOptions options;
  options.segment.preallocate_bytes = 1 << 20;
  auto writer = SessionWriter::Create(folder, cameras, options, {{"version", 1}});
  ASSERT_TRUE(writer) << writer.status().ToString();
  for (const SessionFrameSpec& frame : frames) {
    const cv::Mat pixels = frame.pixels.isContinuous() ? frame.pixels : frame.pixels.clone();
    const RecordMeta meta = testing::PatternMeta(cameras[frame.slot].id, frame.pulse, pixels.cols,
                                                 pixels.rows, pixels.cols);
    ASSERT_TRUE((*writer)->stream(frame.slot)
                    .Append(meta, std::span<const uint8_t>(pixels.data, pixels.total()))
                    .ok());
  }
  FinalizeInput input;
  input.stop_reason = "frame_count";
  ASSERT_TRUE((*writer)->Finalize(input));
}

std::vector<SessionCamera> RigSessionCameras(const Rig& rig) {
  std::vector<SessionCamera> cameras;
  for (const RigCamera& camera : rig.cameras) {
    cameras.push_back({camera.id, camera.name, "sim:" + camera.name,
                       std::string(CameraRoleName(camera.role))});
  }
  return cameras;
}

struct CliRun {
  int code;
  std::string out;
  std::string err;
};

CliRun Footscan(std::vector<std::string> args) {
  args.insert(args.begin(), "footscan");
  std::vector<const char*> argv;
  for (const auto& a : args) argv.push_back(a.c_str());
  std::ostringstream out, err;
  ::testing::internal::CaptureStdout();
  const int code = RunFootscan(static_cast<int>(argv.size()), argv.data(), out, err);
  const std::string captured = ::testing::internal::GetCapturedStdout();
  return {code, out.str() + captured, err.str()};
}

class ReconSimTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = fs::temp_directory_path() / ("footscan_recon_sim_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    sequence_ = new RenderedSequence(RenderRocking());
    std::vector<SessionFrameSpec> frames;
    for (int f = 0; f < kNumFrames; ++f) {
      for (size_t slot = 0; slot < sequence_->rig.cameras.size(); ++slot) {
        frames.push_back({slot, static_cast<frame_id_t>(f), ToCvMat(sequence_->images[f][slot])});
      }
    }
    WriteSession(dir_ / "session", RigSessionCameras(sequence_->rig), frames);
    WriteGroundTruth(dir_ / "truth", sequence_->truth);
    WriteRigFile(dir_ / "rig.json", sequence_->rig);
  }
  static void TearDownTestSuite() {
    delete sequence_;
    sequence_ = nullptr;
    fs::remove_all(dir_);
  }

  // The whole sequence reconstructed with refraction, run as 0:2 and then 0:3 (resumed).
  struct ResumedRun {
    SessionReconSummary first, second;
  };
  static const ResumedRun& Resumed() {
    static const ResumedRun run = [] {
      SessionReconOptions options;
      options.progress = ProgressReporter::Mode::kNever;
      options.frames = ParseFrameRange("0:2");
      ResumedRun r;
      r.first = ReconstructSession(dir_ / "session", sequence_->rig, dir_ / "out", options);
      options.frames = ParseFrameRange("0:3");
      r.second = ReconstructSession(dir_ / "session", sequence_->rig, dir_ / "out", options);
      return r;
    }();
    return run;
  }

  static fs::path dir_;
  static RenderedSequence* sequence_;
};
fs::path ReconSimTest::dir_;
RenderedSequence* ReconSimTest::sequence_ = nullptr;

// Issue 8's targets on the rocking sequence, the foot measured below its leg cut (the subject
// has a closed shank above it, sim/subjects.h; sim/recon_eval.h). Median and p95 accuracy,
// completeness overall and on the sole, and the contact height (p95 0.12 mm since the glass
// snap, recon/glass_snap.h; 0.30 mm with the glass contact vote alone) are met and asserted at
// the target. Not met yet (issue 8 stays open; docs/reconstruction.md): watertightness (1 open
// loop per frame: the scan's top at the scan volume's edge, on the shank, as the top cap is off
// by default), asserted at the measured level plus a margin, so a regression fails here.
TEST_F(ReconSimTest, RockingSequenceAccuracy) {
  const ResumedRun& run = Resumed();
  ASSERT_EQ(run.second.num_ok, 3u) << run.second.BriefReport();
  const ReconEval eval = EvaluateReconOutput(dir_ / "out", dir_ / "truth");
  ASSERT_EQ(eval.frames.size(), 3u);
  std::cout << eval.Report();
  const ReconEvalStats& all = eval.overall;
  EXPECT_LE(all.accuracy_median_mm, 0.3);     // target (measured 0.078)
  EXPECT_LE(all.accuracy_p95_mm, 1.0);        // target (measured 0.617)
  EXPECT_GE(all.completeness, 0.95);          // target (measured 0.990)
  EXPECT_GE(all.completeness_sole, 0.90);     // target (measured 0.9993)
  EXPECT_GT(all.num_contact_vertices, 100u);
  EXPECT_LE(all.contact_height_p95_mm, 0.2);  // target (measured 0.123; 0.30 without the glass
                                              // snap, 0.42 without the contact vote either)
  // Away from the contact rim the surface is on the glass (the vote and the snap); what is left
  // is within 2 mm of the rim, where the true sole lifts off (docs/reconstruction.md).
  size_t rim_vertices = 0;
  for (const RimBandStats& band : all.rim_bands) {
    rim_vertices += band.num_vertices;
    if (band.rim_min_mm >= 2.0 && band.num_vertices > 0) {
      EXPECT_LE(band.height_p95_mm, 0.05) << band.rim_min_mm;  // measured 0.000-0.001
      EXPECT_LE(band.height_median_mm, 0.05) << band.rim_min_mm;  // measured 0.000
    }
  }
  EXPECT_EQ(rim_vertices, all.num_contact_vertices);
  // The foot is measured below its leg cut (z 98-105 mm in these frames).
  for (const FrameEval& frame : eval.frames) {
    EXPECT_GT(frame.max_height_m, 0.09);
    EXPECT_LT(frame.max_height_m, 0.12);
  }
  // With the shank closed the cameras no longer look into the foot's open top: the 50-100 mm
  // band, where the inside views were (p95 3.4 mm without the shank), is accurate now.
  bool found_band = false;
  for (const HeightBandStats& band : all.height_bands) {
    // The snap onto the glass must not pull the scan down where the sole is lifted: the lowest
    // 5 mm stay as accurate as before it (p95 0.534 mm without the snap).
    if (band.z_min_mm == 0.0) {
      EXPECT_LE(band.accuracy_p95_mm, 0.6);  // measured 0.530
    }
    if (band.z_min_mm != 50.0) continue;
    found_band = true;
    EXPECT_LE(band.accuracy_p95_mm, 0.8);  // measured 0.49
    EXPECT_GE(band.completeness, 0.97);    // measured 0.998
  }
  EXPECT_TRUE(found_band);
  for (const ReconFrameRecord& record : run.second.records) {
    const TriMesh mesh = ReadMesh(dir_ / "out" / "frames" / record.mesh_file);
    EXPECT_LE(CountBoundaryLoops(mesh), 2u) << record.frameset;  // measured 1 (target 0)
    EXPECT_EQ(record.summary.num_pods, 6u);
    EXPECT_EQ(record.summary.num_pods_with_depth, 6u);
  }
}

TEST_F(ReconSimTest, ResumedRunComputesOnlyTheNewFrame) {
  const ResumedRun& run = Resumed();
  EXPECT_EQ(run.first.num_computed, 2u);
  EXPECT_EQ(run.first.num_skipped, 0u);
  EXPECT_EQ(run.second.num_computed, 1u);
  EXPECT_EQ(run.second.num_skipped, 2u);
  ASSERT_EQ(run.second.records.size(), 3u);
  for (size_t f = 0; f < 3; ++f) {
    const ReconFrameRecord& record = run.second.records[f];
    EXPECT_EQ(record.frameset, f);
    EXPECT_EQ(record.status, ReconFrameStatus::kOk) << record.error;
    // The skipped frames' records are the first run's, read back from disk.
    if (f < 2) {
      EXPECT_DOUBLE_EQ(record.seconds, run.first.records[f].seconds);
    }
    EXPECT_TRUE(fs::exists(dir_ / "out" / "frames" / record.mesh_file));
  }
  // Stage times are recorded per frame and summed over the run.
  const FramesetReconSummary& s = run.second.records[2].summary;
  EXPECT_GT(s.depth_seconds, 0.0);
  EXPECT_GT(s.fusion_seconds, 0.0);
  EXPECT_GT(s.meshing_seconds, 0.0);
  EXPECT_GE(s.total_seconds, s.masks_seconds + s.depth_seconds + s.fusion_seconds);
  EXPECT_DOUBLE_EQ(run.second.stage_totals.total_seconds, s.total_seconds);
  // summary.json is the second run's and reads back.
  const nlohmann::json summary = ReadJsonFile(dir_ / "out" / "summary.json");
  EXPECT_EQ(summary["format"], "footscan-recon-summary");
  EXPECT_EQ(summary["num_ok"], 3);
  EXPECT_EQ(summary["num_computed"], 1);
  // No temporary is left behind.
  for (const auto& entry : fs::directory_iterator(dir_ / "out" / "frames")) {
    EXPECT_NE(entry.path().filename().string().front(), '.') << entry.path();
  }
}

TEST_F(ReconSimTest, IgnoringRefractionPutsTheSoleOffByMillimetres) {
  const ResumedRun& run = Resumed();
  ASSERT_EQ(run.second.num_ok, 3u);
  SessionReconOptions options;
  options.progress = ProgressReporter::Mode::kNever;
  options.frames = ParseFrameRange("1:2");
  options.recon.refraction = false;
  const SessionReconSummary plain =
      ReconstructSession(dir_ / "session", sequence_->rig, dir_ / "out-no-refraction", options);
  ASSERT_EQ(plain.num_ok, 1u) << plain.BriefReport();
  ReconEvalOptions eval_options;
  const ReconEval with = EvaluateReconOutput(dir_ / "out", dir_ / "truth", eval_options);
  const ReconEval without = EvaluateReconOutput(dir_ / "out-no-refraction", dir_ / "truth");
  ASSERT_EQ(without.frames.size(), 1u);
  const ReconEvalStats& exact = with.frames[1].stats;
  const ReconEvalStats& wrong = without.frames[0].stats;
  std::cout << "sole distance median: exact " << exact.sole_distance_median_mm
            << " mm, refraction ignored " << wrong.sole_distance_median_mm << " mm\n";
  // Paraxially a 12 mm plate of index 1.52 moves what the cameras below see by 4.1 mm.
  EXPECT_GE(wrong.sole_distance_median_mm, 1.0);
  EXPECT_LE(exact.sole_distance_median_mm, 0.3);
}

// A session with problems in some framesets: the others are still reconstructed and every
// problem is recorded with its reason.
TEST_F(ReconSimTest, PerFrameFailuresAreRecordedAndTheOtherFramesDone) {
  std::vector<SessionCamera> cameras = RigSessionCameras(sequence_->rig);
  cameras.push_back({kExtraCamera, "extra", "sim:extra", "above"});
  const size_t extra_slot = cameras.size() - 1;
  const RigCamera& first = sequence_->rig.cameras.front();
  const cv::Mat black(first.height, first.width, CV_8UC1, cv::Scalar(0));
  std::vector<SessionFrameSpec> frames;
  for (size_t slot = 0; slot < sequence_->rig.cameras.size(); ++slot) {
    frames.push_back({slot, 0, ToCvMat(sequence_->images[1][slot])});  // 0: good
    frames.push_back({slot, 1, black});                                 // 1: no foot in view
    frames.push_back({slot, 2, ToCvMat(sequence_->images[1][slot])});  // 2: + extra camera
  }
  frames.push_back({extra_slot, 2, black});
  frames.push_back({extra_slot, 3, black});  // 3: only the uncalibrated camera
  std::sort(frames.begin(), frames.end(), [](const SessionFrameSpec& a, const SessionFrameSpec& b) {
    return a.slot != b.slot ? a.slot < b.slot : a.pulse < b.pulse;
  });
  WriteSession(dir_ / "bad-session", cameras, frames);

  SessionReconOptions options;
  options.progress = ProgressReporter::Mode::kNever;
  const SessionReconSummary summary =
      ReconstructSession(dir_ / "bad-session", sequence_->rig, dir_ / "bad-out", options);
  ASSERT_EQ(summary.records.size(), 4u);
  EXPECT_EQ(summary.num_ok, 1u);
  EXPECT_EQ(summary.num_failed, 3u);
  EXPECT_EQ(summary.records[0].status, ReconFrameStatus::kOk) << summary.records[0].error;
  EXPECT_THAT(summary.records[1].error, ::testing::HasSubstr("foot not in view"));
  EXPECT_THAT(summary.records[2].error, ::testing::HasSubstr("no calibration for it"));
  EXPECT_THAT(summary.records[2].error, ::testing::HasSubstr("camera 99"));
  EXPECT_THAT(summary.records[3].error, ::testing::HasSubstr("camera 99"));
  // The records on disk say the same.
  const ReconFrameRecord on_disk = ReadReconFrameRecord(dir_ / "bad-out" / "frames" / "000001.json");
  EXPECT_EQ(on_disk.status, ReconFrameStatus::kFailed);
  EXPECT_EQ(on_disk.error, summary.records[1].error);
  EXPECT_FALSE(fs::exists(dir_ / "bad-out" / "frames" / "000001.ply"));

  // Leaving the uncalibrated camera out turns frameset 3 into an empty frameset; failed frames
  // are retried, the good one is kept.
  options.skip_uncalibrated_cameras = true;
  options.frames = ParseFrameRange("2:4");
  const SessionReconSummary skipped =
      ReconstructSession(dir_ / "bad-session", sequence_->rig, dir_ / "bad-out", options);
  ASSERT_EQ(skipped.records.size(), 2u);
  EXPECT_EQ(skipped.num_computed, 2u);
  EXPECT_EQ(skipped.records[0].status, ReconFrameStatus::kOk) << skipped.records[0].error;
  EXPECT_THAT(skipped.records[1].error, ::testing::HasSubstr("empty frameset"));
  EXPECT_EQ(skipped.skipped_cameras, std::vector<camera_id_t>{kExtraCamera});
}

TEST_F(ReconSimTest, BadRangesAndOptionsAreRejected) {
  EXPECT_THROW(ParseFrameRange("3:1"), InvalidArgument);
  EXPECT_THROW(ParseFrameRange("a:b"), InvalidArgument);
  EXPECT_THROW(ParseFrameRange("1:2:3"), InvalidArgument);
  EXPECT_EQ(ParseFrameRange("4").end, 5u);
  EXPECT_EQ(ParseFrameRange("2:").first, 2u);
  SessionReconOptions options;
  options.frames = ParseFrameRange("5:9");
  EXPECT_THROW(ReconstructSession(dir_ / "session", sequence_->rig, dir_ / "none", options),
               InvalidArgument);
  options.frames = {};
  options.frames_in_flight = 0;
  EXPECT_THROW(options.Check(), InvalidArgument);
  EXPECT_THROW(ReconstructSession(dir_ / "no-such-session", sequence_->rig, dir_ / "none",
                                  SessionReconOptions{}),
               NotFound);
}

TEST_F(ReconSimTest, CliRoundTrip) {
  const std::string out = (dir_ / "cli-out").string();
  const CliRun run = Footscan({"reconstruct", (dir_ / "session").string(), "--calib",
                               (dir_ / "rig.json").string(), "--frames", "2:3", "-o", out,
                               "--json"});
  ASSERT_EQ(run.code, 0) << run.err;
  const nlohmann::json summary = nlohmann::json::parse(run.out);
  EXPECT_EQ(summary["num_ok"], 1);
  EXPECT_EQ(summary["frame_list"][0]["frameset"], 2);
  EXPECT_TRUE(fs::exists(dir_ / "cli-out" / "frames" / "000002.ply"));

  const CliRun eval = Footscan({"eval", "recon", out, "--truth", (dir_ / "truth").string(), "--json"});
  ASSERT_EQ(eval.code, 0) << eval.err;
  const nlohmann::json metrics = nlohmann::json::parse(eval.out);
  ASSERT_EQ(metrics["frames"].size(), 1u);
  EXPECT_EQ(metrics["frames"][0]["frameset"], 2);
  // The command prints what the library computes.
  const ReconEval direct = EvaluateReconOutput(out, dir_ / "truth");
  EXPECT_DOUBLE_EQ(metrics["overall"]["accuracy_median_mm"].get<double>(),
                   direct.overall.accuracy_median_mm);
  EXPECT_DOUBLE_EQ(metrics["overall"]["completeness"].get<double>(), direct.overall.completeness);
  EXPECT_GT(direct.overall.num_scan_samples, 10000u);

  // A second run has nothing to do; a bad range is a usage error with the reason.
  const CliRun again = Footscan({"reconstruct", (dir_ / "session").string(), "--calib",
                                 (dir_ / "rig.json").string(), "--frames", "2:3", "-o", out,
                                 "--json"});
  ASSERT_EQ(again.code, 0) << again.err;
  EXPECT_EQ(nlohmann::json::parse(again.out)["num_skipped"], 1);
  const CliRun bad = Footscan({"reconstruct", (dir_ / "session").string(), "--calib",
                               (dir_ / "rig.json").string(), "--frames", "x", "-o", out});
  EXPECT_EQ(bad.code, 1);
  EXPECT_THAT(bad.err, ::testing::HasSubstr("--frames 'x'"));
}

}  // namespace
}  // namespace footscan
