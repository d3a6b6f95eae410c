// The deformer stage's safeguards (fitting/fit_frame.h): the network's refit is kept only when it
// explains the scan at least as well as the linear fit, predicted offsets are bounded, and the
// frame record says whether the refit was kept. Networks with a fixed output (zero weights, the
// offset field in the last bias) stand in for trained ones, so each case has a known answer.
#include "fitting/fit_frame.h"

#include <gtest/gtest.h>

#include <cmath>
#include <iostream>
#include <memory>

#include "core/error.h"
#include "fitting/deformer_targets.h"
#include "fitting/deformer_test_util.h"
#include "fitting/fit_sequence.h"
#include "fitting/supr_test_models.h"
#include "sim/fit_eval.h"
#include "sim/fit_eval_scan.h"

namespace footscan {
namespace {

struct Case {
  SimulatedScanFrame data;
  std::shared_ptr<const SuprModel> model;
};

// A right foot half-way through rocking onto the forefoot (t = 0.4 s): a loaded, deformed sole.
Case RockingCase() {
  SubjectOptions subject_options;
  subject_options.side = FootSide::kRight;
  subject_options.seed = 3;
  const Subject subject = MakeSubject(subject_options);
  MotionOptions motion;
  motion.type = MotionType::kRocking;
  SimulatedScanOptions scan;
  scan.seed = 3;
  return {SimulateScanFrame(subject, EvaluateMotion(motion, 0.4), scan), subject.model};
}

FitOptions AllShapes() {
  FitOptions options;
  options.num_betas = -1;
  return options;
}

class DeformerStageTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    c_ = new Case(RockingCase());
    const FootFitter linear_fitter(c_->model, AllShapes());
    scan_ = new PreparedScan(PrepareScan(c_->data.scan.vertices, c_->data.scan.faces,
                                         linear_fitter.options()));
    linear_ = new FrameFit(linear_fitter.Fit(*scan_, linear_fitter.Initialize(*scan_)));
  }
  static void TearDownTestSuite() {
    delete linear_;
    delete scan_;
    delete c_;
  }
  static SurfaceError ErrorOf(const FrameFit& fit, const FootFitter& fitter) {
    return MeasureSurfaceError(fit.surface_vertices, c_->data.frame.deformation.fine_vertices,
                               fitter.surface().fine_faces, c_->data.frame.deformation.fine_contact);
  }
  static Case* c_;
  static PreparedScan* scan_;
  static FrameFit* linear_;
};
Case* DeformerStageTest::c_ = nullptr;
PreparedScan* DeformerStageTest::scan_ = nullptr;
FrameFit* DeformerStageTest::linear_ = nullptr;

// A network that inflates the rest foot by 6 % about its centroid (up to about 8 mm, no rigid
// motion can undo it with the shape fixed): the refit cannot explain the scan as well, so the
// linear fit is kept, bit for bit, and flagged.
TEST_F(DeformerStageTest, AWrongNetworkIsRejectedAndTheLinearFitKept) {
  const VertexMatrix& rest = c_->model->v_template;
  const Eigen::RowVector3d centroid = rest.colwise().mean();
  const VertexMatrix field = 0.06 * (rest.rowwise() - centroid);
  const FootFitter fitter(c_->model, AllShapes(), {ConstantNetwork(*c_->model, field), false});
  const FrameFit fit = fitter.FitDeformer(*scan_, *linear_);
  std::cout << "robust scan residual: linear " << fit.linear_data_residual_m * 1e3
            << " mm, wrong network " << fit.deformer_data_residual_m * 1e3 << " mm\n";
  EXPECT_FALSE(fit.deformer_accepted);
  EXPECT_GT(fit.deformer_data_residual_m, fit.linear_data_residual_m + 1e-4);
  EXPECT_EQ(fit.rest_offsets.rows(), 0);
  ASSERT_TRUE(fit.linear);
  EXPECT_EQ((fit.surface_vertices - linear_->surface_vertices).cwiseAbs().maxCoeff(), 0.0);
  EXPECT_EQ(fit.params.pose, linear_->params.pose);
  EXPECT_EQ(fit.contact, linear_->contact);
  EXPECT_NEAR(fit.linear_data_residual_m,
              ScanDataResidual(*scan_, linear_->surface_vertices, fitter.surface().fine_faces,
                               fitter.options().deformer_residual_cap_m),
              1e-15);
}

// The network that predicts this frame's own registration targets (what a perfect network
// would learn) is accepted and brings the surface closer to the truth in the contact region.
TEST_F(DeformerStageTest, TheRegistrationOffsetsAreAcceptedAndCutTheContactError) {
  const FootFitter linear_fitter(c_->model, AllShapes());
  const DeformerSample sample =
      MakeDeformerSample(linear_fitter, false, *scan_, linear_->params, linear_->contact);
  const FootFitter fitter(c_->model, AllShapes(),
                          {ConstantNetwork(*c_->model, sample.rest_offsets), false});
  const FrameFit fit = fitter.FitDeformer(*scan_, *linear_);
  const SurfaceError linear_error = ErrorOf(*linear_, fitter);
  const SurfaceError error = ErrorOf(fit, fitter);
  std::cout << "robust scan residual " << fit.linear_data_residual_m * 1e3 << " -> "
            << fit.deformer_data_residual_m * 1e3 << " mm; contact error "
            << linear_error.contact_mean_m * 1e3 << " -> " << error.contact_mean_m * 1e3
            << " mm\n";
  EXPECT_TRUE(fit.deformer_accepted);
  EXPECT_LE(fit.deformer_data_residual_m, fit.linear_data_residual_m);
  EXPECT_EQ(fit.rest_offsets.rows(), c_->model->num_vertices());
  EXPECT_LT(error.contact_mean_m, 0.8 * linear_error.contact_mean_m);
}

// Offsets beyond deformer_max_offset_m are shortened to it, keeping their direction; shorter
// ones are untouched. The bound is checked.
TEST_F(DeformerStageTest, PredictedOffsetsAreBounded) {
  VertexMatrix field = VertexMatrix::Zero(c_->model->num_vertices(), 3);
  field.row(0) << 0.030, 0.0, -0.040;  // 50 mm
  field.row(1) << 0.0, 0.005, 0.0;     // 5 mm
  const DeformerStage stage{ConstantNetwork(*c_->model, field), false};
  const VertexMatrix offsets = PredictRestOffsets(stage, linear_->params, linear_->contact, 0.015);
  EXPECT_NEAR(offsets.row(0).norm(), 0.015, 1e-9);
  EXPECT_NEAR(offsets(0, 0) / offsets(0, 2), -0.75, 1e-6);
  EXPECT_NEAR(offsets(1, 1), 0.005, 1e-9);
  EXPECT_THROW(PredictRestOffsets(stage, linear_->params, linear_->contact, 0.0), InvalidArgument);
  FitOptions bad;
  bad.deformer_max_offset_m = -1.0;
  try {
    bad.Check();
    FAIL() << "a negative offset bound was accepted";
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("FitOptions::deformer_max_offset_m"), std::string::npos)
        << e.what();
  }
}

// The frame record says whether the refit was kept: a rejected frame carries no offsets.
TEST(DeformerStageRecord, AcceptedKeyFollowsTheOffsets) {
  FrameFitRecord record;
  record.ok = true;
  record.side = "right";
  record.contact.assign(266, 0);
  record.linear = LinearFitRecord{record.params, record.contact, record.residuals};
  record.mean_rest_offset_m = 0.0008;
  record.max_rest_offset_m = 0.004;
  EXPECT_TRUE(record.ToJson()["deformer"]["accepted"].get<bool>());
  record.mean_rest_offset_m = record.max_rest_offset_m = 0.0;
  EXPECT_FALSE(record.ToJson()["deformer"]["accepted"].get<bool>());
}

}  // namespace
}  // namespace footscan
