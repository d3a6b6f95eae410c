#include "fitting/fit_sequence.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <iostream>

#include "calib/example_rigs.h"
#include "core/error.h"
#include "core/json_io.h"
#include "core/mesh_io.h"
#include "sim/fit_eval.h"
#include "sim/fit_eval_scan.h"
#include "sim/ground_truth.h"

namespace footscan {
namespace {

// A short simulated rocking sequence of a left foot (the fit is not told the side), with a
// sphere at frame 4 and an empty scan at frame 6; the truth written beside it.
struct Sequence {
  std::vector<TriMesh> scans;
  SequenceInput input;
  std::filesystem::path truth_dir;
};

Sequence MakeSequence(const std::filesystem::path& dir, int num_frames = 8, bool bad_frames = true) {
  SubjectOptions subject_options;
  subject_options.side = FootSide::kLeft;
  subject_options.seed = 6;
  const Subject subject = MakeSubject(subject_options);
  MotionOptions motion;
  motion.type = MotionType::kRocking;
  GroundTruth truth;
  truth.rig = MakeExampleLabRig();
  truth.subject = MakeTruthSubject(subject);
  Sequence sequence;
  for (int k = 0; k < num_frames; ++k) {
    const MotionFrame frame = EvaluateMotion(motion, 0.25 * k);
    SimulatedScanOptions scan_options;
    scan_options.seed = static_cast<uint64_t>(k + 1);
    const SimulatedScanFrame data = SimulateScanFrame(subject, frame, scan_options);
    truth.framesets.push_back(
        MakeTruthFrameset(static_cast<frameset_id_t>(k), frame, data.frame, subject.subdivision->fine_faces));
    TriMesh scan = MeshFromArrays(data.scan.vertices, data.scan.faces);
    if (bad_frames && k == 4) {  // a ball of 5 cm radius on the glass
      VertexMatrix v = data.scan.vertices;
      for (int i = 0; i < v.rows(); ++i) {
        const Eigen::Vector3d d = Eigen::Vector3d(v.row(i)).normalized();
        v.row(i) = (0.05 * d + Eigen::Vector3d(0, 0, 0.05)).transpose();
      }
      scan = MeshFromArrays(v, data.scan.faces);
    }
    if (bad_frames && k == 6) scan = TriMesh();
    sequence.scans.push_back(scan);
    sequence.input.framesets.push_back(static_cast<frameset_id_t>(k));
  }
  sequence.truth_dir = dir / "truth";
  WriteGroundTruth(sequence.truth_dir, truth);
  const std::vector<TriMesh>* scans = &sequence.scans;
  sequence.input.load = [scans](size_t i) { return (*scans)[i]; };
  return sequence;
}

TEST(FitSequence, LeftFootSequenceWithBadFramesIsFittedEvaluatedAndResumed) {
  const std::filesystem::path dir = std::filesystem::temp_directory_path() / "footscan_fit_sequence_test";
  std::filesystem::remove_all(dir);
  Sequence sequence = MakeSequence(dir);
  const std::vector<TriMesh>* scans = &sequence.scans;
  sequence.input.load = [scans](size_t i) { return (*scans)[i]; };
  SequenceFitOptions options;
  options.first_frame.num_betas = -1;
  options.tracking.num_betas = -1;
  options.shape_frames = 2;
  options.min_chunk_frames = 4;  // two chunks of four frames
  const std::filesystem::path fit_dir = dir / "fit";
  const SequenceFitSummary summary =
      FitSequence(sequence.input, DefaultRightFootModel(), options, fit_dir);
  std::cout << summary.BriefReport();
  EXPECT_EQ(summary.side, "left");
  EXPECT_EQ(summary.num_fitted, 6);
  EXPECT_EQ(summary.num_failed, 2);
  const FrameFitRecord sphere = ReadFrameRecord(FrameRecordPath(fit_dir, 4));
  EXPECT_FALSE(sphere.ok);
  EXPECT_NE(sphere.error.find("foot"), std::string::npos) << sphere.error;
  const FrameFitRecord empty = ReadFrameRecord(FrameRecordPath(fit_dir, 6));
  EXPECT_NE(empty.error.find("empty"), std::string::npos) << empty.error;
  const FrameFitRecord good = ReadFrameRecord(FrameRecordPath(fit_dir, 5));
  ASSERT_TRUE(good.ok);
  EXPECT_EQ(good.contact.size(), 266u);
  EXPECT_TRUE(good.measurements.has_value());
  EXPECT_EQ(good.params.betas.size(), 20);

  const FitEvaluation evaluation = EvaluateFit(fit_dir, sequence.truth_dir);
  std::cout << evaluation.Table();
  EXPECT_EQ(evaluation.num_fitted, 6);
  EXPECT_EQ(evaluation.num_failed, 2);
  // The surface and length targets hold on every frame; the forefoot-loaded frames of the
  // rocking cycle bulge the ball beyond the linear model (docs/fitting.md, measured figures),
  // so the widths and the contact IoU are held to the looser bounds measured here.
  EXPECT_LT(evaluation.mean_error_m, 0.002);
  EXPECT_LT(evaluation.p95_error_m, 0.003);
  EXPECT_LT(evaluation.max_abs_foot_length_error_m, 0.001);
  EXPECT_GE(evaluation.mean_contact_iou, 0.85);
  EXPECT_LT(evaluation.max_abs_ball_width_error_m, 0.004);
  EXPECT_LT(evaluation.max_abs_heel_width_error_m, 0.002);
  EXPECT_EQ(evaluation.ToJson()["frames"].size(), 8u);

  // Resume: the good frames are kept, the failed ones tried again (and fail again).
  const SequenceFitSummary resumed =
      FitSequence(sequence.input, DefaultRightFootModel(), options, fit_dir);
  EXPECT_EQ(resumed.num_resumed, 6);
  EXPECT_EQ(resumed.num_fitted, 6);
  EXPECT_EQ(resumed.side, "left");
  const nlohmann::json fit_json = ReadJsonFile(fit_dir / "fit.json");
  EXPECT_EQ(fit_json["format"], "footscan-fit");
  EXPECT_EQ(fit_json["frames"].size(), 8u);
  std::filesystem::remove_all(dir);
}

// Distances between corresponding vertices of two frames' model meshes, metres.
Eigen::VectorXd ModelMeshDistances(const std::filesystem::path& a, const std::filesystem::path& b,
                                   frameset_id_t id) {
  std::filesystem::path file = FrameRecordPath(a, id);
  const VertexMatrix va = MeshVertices(ReadMesh(file.replace_extension(".ply")));
  file = FrameRecordPath(b, id);
  const VertexMatrix vb = MeshVertices(ReadMesh(file.replace_extension(".ply")));
  if (va.rows() != vb.rows() || va.rows() == 0) return Eigen::VectorXd::Constant(1, 1e9);
  return (va - vb).rowwise().norm();
}

double ModelMeshDistance(const std::filesystem::path& a, const std::filesystem::path& b,
                         frameset_id_t id) {
  return ModelMeshDistances(a, b, id).maxCoeff();
}

// The batch's fit API: one shape estimate (written and read back), then frame chunks with the
// fixed shape. Two chunks give the frames before the boundary bit-identically and the frames
// from it on within 1 mm mean and 5 mm max model-vertex distance (measured 0.60 / 3.19 mm at
// the boundary, decaying; a chunk start is initialised automatically instead of tracked:
// docs/batch.md, "Chunking and its tolerance"); chunks that start from the previous chunk's last record equal one
// chunk exactly, and a chunk resumes from its records.
TEST(FitSequence, ChunksWithAFixedShapeMatchOneChunk) {
  const std::filesystem::path dir = std::filesystem::temp_directory_path() / "footscan_fit_chunk_test";
  std::filesystem::remove_all(dir);
  Sequence sequence = MakeSequence(dir, 6, false);
  const std::vector<TriMesh>* scans = &sequence.scans;
  sequence.input.load = [scans](size_t i) { return (*scans)[i]; };
  SequenceFitOptions options;
  options.first_frame.num_betas = -1;
  options.tracking.num_betas = -1;
  options.shape_frames = 2;
  options.progress = false;
  const auto model = DefaultRightFootModel();
  const SequenceShape estimated = EstimateSequenceShape(sequence.input, model, options);
  EXPECT_EQ(estimated.side, "left");
  EXPECT_EQ(estimated.framesets, (std::vector<frameset_id_t>{0, 5}));
  WriteSequenceShape(ShapeFilePath(dir), estimated);
  const SequenceShape shape = ReadSequenceShape(ShapeFilePath(dir));
  ASSERT_EQ(shape.betas.size(), 20);
  EXPECT_EQ(shape.betas, estimated.betas);  // JSON doubles round-trip exactly

  const ChunkFitter fitter(model, shape, options);
  const std::filesystem::path one = dir / "one", two = dir / "two", chained = dir / "chained";
  EXPECT_EQ(fitter.Fit(sequence.input, 0, 6, one).num_fitted, 6);
  EXPECT_EQ(fitter.Fit(sequence.input, 0, 3, two).num_fitted, 3);
  EXPECT_EQ(fitter.Fit(sequence.input, 3, 6, two).num_fitted, 3);
  EXPECT_FALSE(ReadFrameRecord(FrameRecordPath(two, 3)).tracked);
  EXPECT_TRUE(ReadFrameRecord(FrameRecordPath(one, 3)).tracked);
  for (frameset_id_t id = 0; id < 6; ++id) {
    const Eigen::VectorXd distances = ModelMeshDistances(one, two, id);
    std::cout << "frameset " << id << ": one vs two chunks, model vertices mean "
              << distances.mean() * 1e3 << " mm, max " << distances.maxCoeff() * 1e3 << " mm\n";
    if (id < 3) {
      EXPECT_EQ(distances.maxCoeff(), 0.0) << "frameset " << id;
    } else {
      EXPECT_LT(distances.mean(), 0.001) << "frameset " << id;
      EXPECT_LT(distances.maxCoeff(), 0.005) << "frameset " << id;
    }
  }

  SequenceFitOptions chain_options = options;
  chain_options.chunk_from_previous = true;
  const ChunkFitter chain(model, shape, chain_options);
  chain.Fit(sequence.input, 0, 3, chained);
  chain.Fit(sequence.input, 3, 6, chained);
  EXPECT_TRUE(ReadFrameRecord(FrameRecordPath(chained, 3)).tracked);
  for (frameset_id_t id = 0; id < 6; ++id) {
    EXPECT_EQ(ModelMeshDistance(one, chained, id), 0.0) << "frameset " << id;
  }
  // Resume: a chunk with one record lost fits only that frame, from the record before it.
  std::filesystem::remove(FrameRecordPath(chained, 4));
  const ChunkFitSummary resumed = chain.Fit(sequence.input, 3, 6, chained);
  EXPECT_EQ(resumed.num_resumed, 2);
  EXPECT_EQ(resumed.num_fitted, 1);
  EXPECT_EQ(ModelMeshDistance(one, chained, 4), 0.0);

  const SequenceFitSummary summary =
      WriteFitSummary(sequence.input.framesets, shape, fitter.model().name, options, two, {});
  EXPECT_EQ(summary.num_fitted, 6);
  EXPECT_EQ(summary.side, "left");
  EXPECT_EQ(ReadJsonFile(two / "fit.json")["frames"].size(), 6u);
  nlohmann::json bad = shape.ToJson();
  bad["side"] = "both";
  try {
    SequenceShape::FromJson(bad, "fit/shape.json");
    FAIL();
  } catch (const ParseError& e) {
    EXPECT_NE(std::string(e.what()).find("fit/shape.json"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("side"), std::string::npos) << e.what();
  }
  std::filesystem::remove_all(dir);
}

TEST(FitSequence, RecordsAreReadBackAndBadRecordsNamed) {
  FrameFitRecord record;
  record.frameset = 3;
  record.ok = true;
  record.side = "right";
  record.params = FootFitParams::Zero(*DefaultRightFootModel(), 2);
  record.params.pose[4] = 0.25;
  record.params.betas << 1.5, -0.5;
  record.contact = {1, 0, 1};
  record.residuals.scan_to_model_rms_m = 0.0004;
  const FrameFitRecord back = FrameFitRecord::FromJson(record.ToJson(), "x.json");
  EXPECT_EQ(back.frameset, 3u);
  EXPECT_EQ(back.params.pose.size(), 36);
  EXPECT_DOUBLE_EQ(back.params.pose[4], 0.25);
  EXPECT_DOUBLE_EQ(back.params.betas[0], 1.5);
  EXPECT_EQ(back.contact, record.contact);
  EXPECT_DOUBLE_EQ(back.residuals.scan_to_model_rms_m, 0.0004);
  EXPECT_FALSE(back.linear.has_value());
  // A deformer record keeps its linear-only fit.
  record.linear = LinearFitRecord{record.params, {0, 0, 1}, record.residuals};
  record.linear->params.pose[4] = 0.2;
  record.linear->residuals.scan_to_model_rms_m = 0.0007;
  record.mean_rest_offset_m = 0.0005;
  record.max_rest_offset_m = 0.004;
  const FrameFitRecord deformer = FrameFitRecord::FromJson(record.ToJson(), "x.json");
  ASSERT_TRUE(deformer.linear.has_value());
  EXPECT_DOUBLE_EQ(deformer.linear->params.pose[4], 0.2);
  EXPECT_EQ(deformer.linear->contact, (std::vector<uint8_t>{0, 0, 1}));
  EXPECT_DOUBLE_EQ(deformer.linear->residuals.scan_to_model_rms_m, 0.0007);
  EXPECT_DOUBLE_EQ(deformer.max_rest_offset_m, 0.004);
  // Version 1 records (before the deformer stage) still read.
  nlohmann::json v1 = record.ToJson();
  v1["version"] = 1;
  v1.erase("linear");
  v1.erase("deformer");
  EXPECT_FALSE(FrameFitRecord::FromJson(v1, "x.json").linear.has_value());
  nlohmann::json bad = record.ToJson();
  bad["version"] = 7;
  try {
    FrameFitRecord::FromJson(bad, "frames/000003.json");
    FAIL();
  } catch (const ParseError& e) {
    EXPECT_NE(std::string(e.what()).find("frames/000003.json"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("version"), std::string::npos) << e.what();
  }
  EXPECT_THROW(ReconFrames("/nonexistent/recon"), NotFound);
}

}  // namespace
}  // namespace footscan
