// `footscan fit SESSION --recon OUT -o FIT` and `footscan eval fit` end to end in-process, on a
// reconstruction folder in the documented layout (OUT/frames/NNNNNN.ply) written from simulated
// scans of a right foot (rocking), with a ball and an empty mesh among the frames: the good
// frames are fitted and evaluated, the bad ones get failed records naming the problem; a
// second run resumes (skips the finished frames, redoes a deleted one); a model file of another
// part and a missing recon folder are clear errors (issue 9).
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include "calib/example_rigs.h"
#include "core/json_io.h"
#include "core/mesh_io.h"
#include "fitting/fit_sequence.h"
#include "fitting/supr_io.h"
#include "fitting/supr_test_models.h"
#include "sim/fit_eval_scan.h"
#include "sim/ground_truth.h"
#include "tools/command_registry.h"

namespace footscan {
namespace {

constexpr int kFrames = 5;  // 0, 1, 3 feet; 2 a ball; 4 an empty mesh

std::filesystem::path TempFolder(const std::string& name) {
  const std::filesystem::path folder =
      std::filesystem::path(FOOTSCAN_BINARY_DIR) / "tmp" / "cmd_fit_test" / name;
  std::filesystem::remove_all(folder);
  std::filesystem::create_directories(folder);
  return folder;
}

struct CommandRun {
  int code = 0;
  std::string out, err;
};

CommandRun RunCommand(std::vector<std::string> args) {
  args.insert(args.begin(), "footscan");
  std::vector<const char*> argv;
  for (const std::string& a : args) argv.push_back(a.c_str());
  std::ostringstream out, err;
  testing::internal::CaptureStdout();
  CommandRun run;
  run.code = RunFootscan(static_cast<int>(argv.size()), argv.data(), out, err);
  run.out = testing::internal::GetCapturedStdout() + out.str();
  run.err = err.str();
  return run;
}

// A session folder, OUT/frames/NNNNNN.ply and the simulator's truth for them.
struct Data {
  std::filesystem::path session, recon, truth;
};

Data WriteRecon(const std::filesystem::path& dir) {
  Data data{dir / "session", dir / "recon", dir / "truth"};
  std::filesystem::create_directories(data.session);
  std::filesystem::create_directories(data.recon / "frames");
  SubjectOptions subject_options;
  subject_options.side = FootSide::kRight;
  subject_options.seed = 3;
  const Subject subject = MakeSubject(subject_options);
  MotionOptions motion;
  motion.type = MotionType::kRocking;
  GroundTruth truth;
  truth.rig = MakeExampleLabRig();
  truth.subject = MakeTruthSubject(subject);
  for (int k = 0; k < kFrames; ++k) {
    const MotionFrame frame = EvaluateMotion(motion, 0.3 + 0.05 * k);
    SimulatedScanOptions scan_options;
    scan_options.seed = static_cast<uint64_t>(k + 1);
    const SimulatedScanFrame scan = SimulateScanFrame(subject, frame, scan_options);
    truth.framesets.push_back(MakeTruthFrameset(static_cast<frameset_id_t>(k), frame, scan.frame,
                                                subject.subdivision->fine_faces));
    VertexMatrix v = scan.scan.vertices;
    if (k == 2) {  // a ball of 5 cm radius on the glass
      for (int i = 0; i < v.rows(); ++i) {
        const Eigen::Vector3d d = Eigen::Vector3d(v.row(i)).normalized();
        v.row(i) = (0.05 * d + Eigen::Vector3d(0, 0, 0.05)).transpose();
      }
    }
    char name[16];
    std::snprintf(name, sizeof(name), "%06d.ply", k);
    const std::filesystem::path mesh = data.recon / "frames" / name;
    if (k == 4) {  // an empty mesh: a valid PLY without vertices
      std::ofstream(mesh) << "ply\nformat ascii 1.0\nelement vertex 0\nproperty float x\n"
                             "property float y\nproperty float z\nelement face 0\n"
                             "property list uchar int vertex_indices\nend_header\n";
    } else {
      WriteMesh(mesh, MeshFromArrays(v, scan.scan.faces));
    }
  }
  WriteGroundTruth(data.truth, truth);
  return data;
}

std::vector<std::string> FitArgs(const Data& data, const std::filesystem::path& fit) {
  return {"fit", data.session.string(), "--recon", data.recon.string(), "-o", fit.string(),
          "--shape-frames", "1", "--betas", "10", "--json", "--threads", "1"};
}

TEST(CmdFit, FitsResumesAndReportsBadFrames) {
  const std::filesystem::path dir = TempFolder("sequence");
  const Data data = WriteRecon(dir);
  const std::filesystem::path fit = dir / "fit";

  // First run: three feet fitted, the ball and the empty mesh failed with their reasons.
  const CommandRun first = RunCommand(FitArgs(data, fit));
  ASSERT_EQ(first.code, 0) << first.err;
  const nlohmann::json summary = nlohmann::json::parse(first.out);
  EXPECT_EQ(summary["num_frames"], kFrames);
  EXPECT_EQ(summary["num_fitted"], 3);
  EXPECT_EQ(summary["num_failed"], 2);
  EXPECT_EQ(summary["num_resumed"], 0);
  EXPECT_EQ(summary["side"], "right");
  ASSERT_EQ(summary["errors"].size(), 2u);
  const std::string ball = summary["errors"][0], empty = summary["errors"][1];
  EXPECT_NE(ball.find("frameset 2"), std::string::npos) << ball;
  EXPECT_NE(ball.find("foot"), std::string::npos) << ball;
  EXPECT_NE(empty.find("frameset 4"), std::string::npos) << empty;
  EXPECT_NE(empty.find("empty"), std::string::npos) << empty;
  EXPECT_TRUE(std::filesystem::exists(fit / "fit.json"));
  for (int k : {0, 1, 3}) {
    const FrameFitRecord record = ReadFrameRecord(FrameRecordPath(fit, k));
    EXPECT_TRUE(record.ok) << k << ": " << record.error;
    EXPECT_LT(record.residuals.scan_to_model_rms_m, 0.0015) << k;
    EXPECT_EQ(record.contact.size(), 266u);
    ASSERT_TRUE(record.measurements.has_value()) << k;
    EXPECT_NEAR(record.measurements->foot_length_m, 0.25, 0.05) << k;
    EXPECT_TRUE(std::filesystem::exists(FrameSurfacePath(fit, k))) << k;
  }
  EXPECT_FALSE(ReadFrameRecord(FrameRecordPath(fit, 2)).ok);

  // Evaluation against the truth: the fitted frames within the 2 mm mean error.
  const CommandRun eval = RunCommand({"eval", "fit", fit.string(), "--truth", data.truth.string(), "--json"});
  ASSERT_EQ(eval.code, 0) << eval.err;
  const nlohmann::json evaluation = nlohmann::json::parse(eval.out);
  ASSERT_TRUE(evaluation.contains("mean_error_mm")) << eval.out;
  std::cout << "eval: mean " << evaluation["mean_error_mm"] << " mm, p95 "
            << evaluation["p95_error_mm"] << " mm, contact IoU " << evaluation["mean_contact_iou"]
            << ", max |length / ball / heel error| " << evaluation["max_abs_foot_length_error_mm"]
            << " / " << evaluation["max_abs_ball_width_error_mm"] << " / "
            << evaluation["max_abs_heel_width_error_mm"] << " mm\n";
  EXPECT_EQ(evaluation["num_fitted"], 3);
  EXPECT_EQ(evaluation["num_failed"], 2);
  EXPECT_LT(evaluation["mean_error_mm"].get<double>(), 2.0);
  EXPECT_LT(evaluation["max_abs_foot_length_error_mm"].get<double>(), 2.0);

  // Second run: the finished frames are skipped, a deleted record is fitted again, the bad
  // frames are tried again and fail the same way.
  const auto record_time = std::filesystem::last_write_time(FrameRecordPath(fit, 0));
  std::filesystem::remove(FrameRecordPath(fit, 1));
  const CommandRun second = RunCommand(FitArgs(data, fit));
  ASSERT_EQ(second.code, 0) << second.err;
  const nlohmann::json resumed = nlohmann::json::parse(second.out);
  EXPECT_EQ(resumed["num_resumed"], 2);
  EXPECT_EQ(resumed["num_fitted"], 3);
  EXPECT_EQ(resumed["num_failed"], 2);
  EXPECT_EQ(std::filesystem::last_write_time(FrameRecordPath(fit, 0)), record_time);
  EXPECT_TRUE(ReadFrameRecord(FrameRecordPath(fit, 1)).ok);

  // The readable summary without --json.
  std::vector<std::string> args = FitArgs(data, fit);
  args.erase(std::find(args.begin(), args.end(), "--json"));
  const CommandRun text = RunCommand(args);
  ASSERT_EQ(text.code, 0) << text.err;
  EXPECT_NE(text.out.find("output: " + fit.string()), std::string::npos) << text.out;
}

TEST(CmdFit, ModelOfAnotherPartAndMissingInputsAreClearErrors) {
  const std::filesystem::path dir = TempFolder("errors");
  const Data data{dir / "session", dir / "recon", dir / "truth"};
  std::filesystem::create_directories(data.session);
  std::filesystem::create_directories(data.recon / "frames");
  // A recon folder without frame meshes.
  const CommandRun no_frames = RunCommand(FitArgs(data, dir / "fit"));
  EXPECT_EQ(no_frames.code, 1);
  EXPECT_NE(no_frames.err.find("no frame meshes"), std::string::npos) << no_frames.err;
  // A model file of a 16-joint part (e.g. a hand).
  FaceMatrix triangle(1, 3);
  triangle << 0, 1, 2;
  WriteMesh(data.recon / "frames" / "000000.ply",
            MeshFromArrays(VertexMatrix::Identity(3, 3) * 0.01, triangle));
  RandomSuprModelOptions options;
  options.num_joints = 16;
  const std::filesystem::path hand = dir / "hand.npz";
  SaveSuprModel(hand, MakeRandomSuprModel(options));
  std::vector<std::string> args = FitArgs(data, dir / "fit");
  args.insert(args.end(), {"--model", hand.string()});
  const CommandRun model = RunCommand(args);
  EXPECT_EQ(model.code, 1);
  EXPECT_NE(model.err.find("16 joints: not a SUPR-Foot model"), std::string::npos) << model.err;
  EXPECT_FALSE(std::filesystem::exists(dir / "fit" / "fit.json"));
  // A session folder that does not exist.
  args = FitArgs(data, dir / "fit");
  args[1] = (dir / "no-session").string();
  const CommandRun session = RunCommand(args);
  EXPECT_EQ(session.code, 1);
  EXPECT_NE(session.err.find("does not exist"), std::string::npos) << session.err;
}

}  // namespace
}  // namespace footscan
