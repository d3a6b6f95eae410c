#include "fitting/deformer_targets.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <iostream>
#include <random>

#include "core/error.h"
#include "core/mesh_io.h"
#include "fitting/fit_sequence.h"
#include "sim/fit_eval.h"
#include "sim/fit_eval_scan.h"

namespace footscan {
namespace {

FitOptions AllShapes() {
  FitOptions options;
  options.num_betas = -1;
  return options;
}

// d -> delta = B^-1 (R W)^T d and back through the forward pass: the model vertices with the
// rest offsets are the fitted ones plus d (to rounding).
TEST(DeformerTargets, RestPoseOffsetsReproduceTheWorldOffsets) {
  const FootFitter fitter(DefaultRightFootModel(), AllShapes());
  const SuprModel& model = fitter.model();
  std::mt19937 rng(4);
  std::uniform_real_distribution<double> u(-0.3, 0.3);
  FootFitParams params = FootFitParams::Zero(model, 5);
  params.rotation << 0.1, -0.2, 2.0;
  params.translation << 0.01, -0.02, 0.03;
  for (int i = 0; i < params.pose.size(); ++i) params.pose[i] = u(rng);
  for (int i = 0; i < 5; ++i) params.betas[i] = 3 * u(rng);
  VertexMatrix d(model.num_vertices(), 3);
  for (int i = 0; i < d.size(); ++i) d.data()[i] = 0.01 * u(rng);
  const VertexMatrix rest = RestPoseOffsets(model, fitter.evaluator(), params, d);
  const VertexMatrix plain = FootWorldVertices(fitter.evaluator(), params);
  const VertexMatrix moved = FootWorldVertices(fitter.evaluator(), params, &rest);
  EXPECT_LT((moved - plain - d).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_THROW(RestPoseOffsets(model, fitter.evaluator(), params, VertexMatrix::Zero(3, 3)),
               InvalidArgument);
}

// The heel raise's forefoot bulge is beyond the linear model (docs/fitting.md): the
// registration of the scan in the model's topology follows it, measured against the truth.
TEST(DeformerTargets, RegistrationFollowsTheTrueDeformedSurface) {
  SubjectOptions subject_options;
  subject_options.seed = 2;
  const Subject subject = MakeSubject(subject_options);
  MotionOptions motion;
  motion.type = MotionType::kHeelRaise;
  SimulatedScanOptions scan_options;
  scan_options.seed = 2;
  const SimulatedScanFrame data = SimulateScanFrame(subject, EvaluateMotion(motion, 0.5), scan_options);
  const FootFitter fitter(subject.model, AllShapes());
  const PreparedScan scan = PrepareScan(data.scan.vertices, data.scan.faces, fitter.options());
  const FrameFit fit = fitter.Fit(scan, fitter.Initialize(scan));
  const DeformerSample sample = MakeDeformerSample(fitter, false, scan, fit.params, fit.contact);
  const auto& truth = data.frame.deformation;
  const FaceMatrix& faces = fitter.surface().fine_faces;
  const SurfaceError linear =
      MeasureSurfaceError(fit.surface_vertices, truth.fine_vertices, faces, truth.fine_contact);
  const SurfaceError registered = MeasureSurfaceError(sample.registration.surface_vertices,
                                                      truth.fine_vertices, faces, truth.fine_contact);
  std::cout << "linear fit: mean " << linear.mean_m * 1e3 << " mm, contact " << linear.contact_mean_m * 1e3
            << " mm, p95 " << linear.p95_m * 1e3 << " mm; registration: mean "
            << registered.mean_m * 1e3 << " mm, contact " << registered.contact_mean_m * 1e3
            << " mm, p95 " << registered.p95_m * 1e3 << " mm; scan RMS "
            << sample.registration.scan_rms_before_m * 1e3 << " -> "
            << sample.registration.scan_rms_after_m * 1e3 << " mm; max offset "
            << sample.rest_offsets.rowwise().norm().maxCoeff() * 1e3 << " mm\n";
  EXPECT_LT(sample.registration.scan_rms_after_m, 0.7 * sample.registration.scan_rms_before_m);
  EXPECT_LT(registered.mean_m, 0.7 * linear.mean_m);
  EXPECT_LT(registered.contact_mean_m, 0.6 * linear.contact_mean_m);
  EXPECT_EQ(sample.pose.size(), 39);
  EXPECT_EQ(sample.contact, fit.contact);
}

// Fit runs on disk (FitSequence output) become a dataset: one sample per fitted frame, one
// group per run; a missing run is an error naming its fit.json.
TEST(DeformerTargets, DatasetFromFitRuns) {
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / "footscan_deformer_targets_test";
  std::filesystem::remove_all(dir);
  SubjectOptions subject_options;
  subject_options.seed = 4;
  const Subject subject = MakeSubject(subject_options);
  MotionOptions motion;
  std::filesystem::create_directories(dir / "recon" / "frames");
  for (int k = 0; k < 3; ++k) {
    SimulatedScanOptions scan_options;
    scan_options.seed = static_cast<uint64_t>(k + 1);
    const SimulatedScanFrame data = SimulateScanFrame(subject, EvaluateMotion(motion, 0.3 * k), scan_options);
    WriteMesh(dir / "recon" / "frames" / ("00000" + std::to_string(k) + ".ply"),
              MeshFromArrays(data.scan.vertices, data.scan.faces));
  }
  SequenceFitOptions options;
  options.side = "right";
  options.shape_frames = 1;
  options.progress = false;
  FitSequence(ReconFrames(dir / "recon"), DefaultRightFootModel(), options, dir / "fit",
              {{"session", "none"}, {"recon", (dir / "recon").string()}});
  DeformerDatasetSummary summary;
  const DeformerDataset dataset =
      BuildDeformerDataset({dir / "fit"}, DefaultRightFootModel(), {}, &summary);
  EXPECT_EQ(dataset.num_samples(), 3);
  EXPECT_EQ(summary.num_samples, 3);
  EXPECT_EQ(dataset.inputs.rows(), 320);
  EXPECT_EQ(dataset.targets.rows(), 3 * 266);
  ASSERT_EQ(dataset.group_names.size(), 1u);
  EXPECT_EQ(dataset.group_names[0], (dir / "fit").string());  // each run is its own group
  EXPECT_NO_THROW(dataset.Check());
  EXPECT_LT(summary.mean_scan_rms_after_m, summary.mean_scan_rms_before_m);
  EXPECT_GT(summary.max_offset_m, 0.001);   // the pressed heel
  EXPECT_LT(summary.max_offset_m, 0.02);
  try {
    BuildDeformerDataset({dir / "missing"}, DefaultRightFootModel());
    FAIL() << "a missing fit run was accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("fit.json"), std::string::npos) << e.what();
  }
  std::filesystem::remove_all(dir);
}

TEST(DeformerTargets, OptionsNameTheField) {
  RegistrationOptions options;
  options.damping_weight = 0.0;
  try {
    options.Check();
    FAIL();
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("damping_weight"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace footscan
