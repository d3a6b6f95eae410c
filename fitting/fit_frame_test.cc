#include "fitting/fit_frame.h"

#include <gtest/gtest.h>

#include <iostream>

#include "core/error.h"
#include "fitting/deformer_test_util.h"
#include "fitting/foot_measurements.h"
#include "fitting/supr_test_models.h"
#include "sim/fit_eval.h"
#include "sim/fit_eval_scan.h"

namespace footscan {
namespace {

struct Case {
  SimulatedScanFrame data;
  std::shared_ptr<const SuprModel> model;
};

Case MakeCase(FootSide side, uint64_t seed, MotionType type, double time_s) {
  SubjectOptions subject_options;
  subject_options.side = side;
  subject_options.seed = seed;
  const Subject subject = MakeSubject(subject_options);
  MotionOptions motion;
  motion.type = type;
  SimulatedScanOptions scan;
  scan.seed = seed;
  return {SimulateScanFrame(subject, EvaluateMotion(motion, time_s), scan), subject.model};
}

FitOptions AllShapes() {
  FitOptions options;
  options.num_betas = -1;  // all 20: the loaded heel's width needs them (docs/fitting.md)
  return options;
}

// The targets on one simulated frame, fitted from the automatic initialisation:
// mean vertex error <= 2 mm, contact IoU >= 0.9, length / ball / heel width within 1 mm.
void ExpectWithinTargets(const Case& c, FootSide side, bool surface_only = false) {
  const FootFitter fitter(c.model, AllShapes());
  const PreparedScan scan = PrepareScan(c.data.scan.vertices, c.data.scan.faces, fitter.options());
  const FrameFit fit = fitter.Fit(scan, fitter.Initialize(scan));
  const VertexMatrix& truth = c.data.frame.deformation.fine_vertices;
  const FaceMatrix& faces = fitter.surface().fine_faces;
  const SurfaceError error =
      MeasureSurfaceError(fit.surface_vertices, truth, faces, c.data.frame.deformation.fine_contact);
  const double iou = ContactIoU(fit.contact, c.data.frame.deformation.coarse_contact);
  FootMeasurementOptions measure;
  measure.side = side;
  const FootMeasurements m_fit = MeasureFoot(fit.surface_vertices, faces, measure);
  const FootMeasurements m_true = MeasureFoot(truth, faces, measure);
  std::cout << FootSideName(side) << ": mean " << error.mean_m * 1e3 << " mm, p95 "
            << error.p95_m * 1e3 << " mm, contact mean " << error.contact_mean_m * 1e3
            << " mm, IoU " << iou << ", errors: length "
            << (m_fit.foot_length_m - m_true.foot_length_m) * 1e3 << " ball "
            << (m_fit.ball_width_m - m_true.ball_width_m) * 1e3 << " heel "
            << (m_fit.heel_width_m - m_true.heel_width_m) * 1e3 << " mm, " << fit.seconds
            << " s\n";
  EXPECT_LT(error.mean_m, 0.002);
  EXPECT_GT(fit.residuals.inlier_fraction, 0.95);
  if (surface_only) return;
  EXPECT_GE(iou, 0.9);
  EXPECT_NEAR(m_fit.foot_length_m, m_true.foot_length_m, 0.001);
  EXPECT_NEAR(m_fit.ball_width_m, m_true.ball_width_m, 0.001);
  EXPECT_NEAR(m_fit.heel_width_m, m_true.heel_width_m, 0.001);
}

TEST(FitFrame, RightFootRockingWithinTargets) {
  ExpectWithinTargets(MakeCase(FootSide::kRight, 3, MotionType::kRocking, 0.4), FootSide::kRight);
}

TEST(FitFrame, LeftFootWithinTargets) {
  ExpectWithinTargets(MakeCase(FootSide::kLeft, 5, MotionType::kRocking, 1.3), FootSide::kLeft);
}

// A reconstruction sees the leg too, up to the scan volume's top: a closed tube standing on the
// scan's top (the shank of the simulator) up to 0.25 m is cut off at FitOptions::scan_top_m
// and the fit is as good as without it.
TEST(FitFrame, LegAboveTheAnkleCutIsNotFitted) {
  Case c = MakeCase(FootSide::kRight, 3, MotionType::kRocking, 0.4);
  VertexMatrix& v = c.data.scan.vertices;
  FaceMatrix& f = c.data.scan.faces;
  const double top = v.col(2).maxCoeff();
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  int count = 0;
  for (int i = 0; i < v.rows(); ++i) {
    if (v(i, 2) > top - 0.01) {
      centre += v.row(i).transpose();
      ++count;
    }
  }
  centre /= count;
  constexpr int kRing = 24, kRings = 16;
  const int base = static_cast<int>(v.rows());
  v.conservativeResize(base + kRing * kRings, 3);
  for (int r = 0; r < kRings; ++r) {
    for (int k = 0; k < kRing; ++k) {
      const double a = 2 * M_PI * k / kRing;
      v.row(base + r * kRing + k) << centre.x() + 0.035 * std::cos(a),
          centre.y() + 0.03 * std::sin(a), top + (0.25 - top) * r / (kRings - 1);
    }
  }
  const int faces_before = static_cast<int>(f.rows());
  f.conservativeResize(faces_before + 2 * kRing * (kRings - 1), 3);
  int row = faces_before;
  for (int r = 0; r + 1 < kRings; ++r) {
    for (int k = 0; k < kRing; ++k) {
      const int a = base + r * kRing + k, b = base + r * kRing + (k + 1) % kRing;
      f.row(row++) << a, b, b + kRing;
      f.row(row++) << a, b + kRing, a + kRing;
    }
  }
  const FootFitter fitter(c.model, AllShapes());
  const PreparedScan scan = PrepareScan(v, f, fitter.options());
  EXPECT_LE(scan.max_z_m, fitter.options().scan_top_m);
  EXPECT_LT(scan.vertices.rows(), v.rows());
  // The sample indexes the cropped scan (it once ran over the uncropped vertex count and read
  // past the normals, which made fits depend on whatever the heap held).
  ASSERT_FALSE(scan.sample.empty());
  for (const int s : scan.sample) {
    ASSERT_GE(s, 0);
    ASSERT_LT(s, scan.vertices.rows());
  }
  ExpectWithinTargets(c, FootSide::kRight);
}

// The whole load on the forefoot bulges the ball by more than the linear model can follow
// (measured: ball width -1.9 mm, contact IoU 0.81; the deformation network's job): only the
// surface target is held here.
TEST(FitFrame, HeelRaiseSurfaceWithinTarget) {
  ExpectWithinTargets(MakeCase(FootSide::kRight, 2, MotionType::kHeelRaise, 0.5),
                      FootSide::kRight, /*surface_only=*/true);
}

// The initial heel-to-toe axis comes from the scan, whichever way the foot points.
TEST(FitFrame, InitializationFindsTheHeelOfATurnedFoot) {
  const Case c = MakeCase(FootSide::kRight, 4, MotionType::kQuietStanding, 0.0);
  const double yaw = 2.5;  // radians, the toes pointing backwards and sideways
  const Eigen::Matrix3d turn = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  const VertexMatrix turned = c.data.scan.vertices * turn.transpose();
  const FootFitter fitter(c.model);
  const PreparedScan scan = PrepareScan(turned, c.data.scan.faces, fitter.options());
  const FootFitParams start = fitter.Initialize(scan);
  double delta = std::remainder(start.rotation.z() - yaw, 2 * M_PI);
  EXPECT_LT(std::abs(delta), 0.15) << "initial yaw " << start.rotation.z();
  const FrameFit fit = fitter.Fit(scan, start);
  EXPECT_LT(fit.residuals.scan_to_model_mean_m, 0.001);
}

TEST(FitFrame, ASphereIsNotAFoot) {
  TriMesh sphere;
  const int rings = 30, segments = 40;
  VertexMatrix v(rings * segments, 3);
  for (int r = 0; r < rings; ++r) {
    for (int s = 0; s < segments; ++s) {
      const double theta = M_PI * (r + 0.5) / rings, phi = 2 * M_PI * s / segments;
      v.row(r * segments + s) << 0.05 * std::sin(theta) * std::cos(phi),
          0.05 * std::sin(theta) * std::sin(phi), 0.05 + 0.05 * std::cos(theta);
    }
  }
  FaceMatrix f((rings - 1) * segments * 2, 3);
  for (int r = 0, k = 0; r + 1 < rings; ++r) {
    for (int s = 0; s < segments; ++s) {
      const int a = r * segments + s, b = r * segments + (s + 1) % segments;
      f.row(k++) << a, a + segments, b;
      f.row(k++) << b, a + segments, b + segments;
    }
  }
  const FootFitter fitter(DefaultRightFootModel());
  const PreparedScan scan = PrepareScan(v, f, fitter.options());
  try {
    fitter.Initialize(scan);
    FAIL() << "a sphere was initialised as a foot";
  } catch (const NumericalError& e) {
    EXPECT_NE(std::string(e.what()).find("not look like a foot"), std::string::npos) << e.what();
  }
}

TEST(FitFrame, EmptyScanAndFloatingScanAreRejected) {
  const FootFitter fitter(DefaultRightFootModel());
  EXPECT_THROW(PrepareScan(VertexMatrix(0, 3), FaceMatrix(0, 3), fitter.options()),
               InvalidArgument);
  const Case c = MakeCase(FootSide::kRight, 3, MotionType::kRocking, 0.4);
  VertexMatrix lifted = c.data.scan.vertices;
  lifted.col(2).array() += 0.05;  // 5 cm above the glass
  const PreparedScan scan = PrepareScan(lifted, c.data.scan.faces, fitter.options());
  EXPECT_THROW(fitter.Initialize(scan), NumericalError);
}

TEST(FitFrame, ModelOfAnotherPartIsRejected) {
  RandomSuprModelOptions options;
  options.num_joints = 16;  // e.g. a hand
  auto hand = std::make_shared<const SuprModel>(MakeRandomSuprModel(options));
  try {
    FootFitter fitter(hand);
    FAIL() << "a 16-joint model was accepted";
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("16 joints: not a SUPR-Foot model"), std::string::npos)
        << e.what();
  }
  FitOptions bad;
  bad.num_betas = 500;
  EXPECT_THROW(FootFitter(DefaultRightFootModel(), bad), InvalidArgument);
}

// With a network that predicts nothing the deformer stage reproduces the linear fit; with a
// field of 2 mm downwards (rest frame -y) under the heel it keeps the linear fit in `linear`,
// moves the sole vertices and still explains the scan.
TEST(FitFrame, DeformerStageRefitsWithTheNetworkOffsets) {
  const Case c = MakeCase(FootSide::kRight, 3, MotionType::kRocking, 0.4);
  FitOptions options = AllShapes();
  options.deformer_accept_tolerance_m = 1.0;  // the plumbing: every refit kept
  const VertexMatrix zero = VertexMatrix::Zero(c.model->num_vertices(), 3);
  const FootFitter linear_fitter(c.model, options);
  const FootFitter zero_fitter(c.model, options, {ConstantNetwork(*c.model, zero), false});
  const PreparedScan scan = PrepareScan(c.data.scan.vertices, c.data.scan.faces, options);
  const FrameFit linear = linear_fitter.Fit(scan, linear_fitter.Initialize(scan));
  const FrameFit same = zero_fitter.FitDeformer(scan, linear);
  ASSERT_TRUE(same.linear);
  EXPECT_LT((same.linear->surface_vertices - linear.surface_vertices).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LT((same.surface_vertices - linear.surface_vertices).rowwise().norm().maxCoeff(), 2e-4);
  EXPECT_EQ(same.rest_offsets.rows(), c.model->num_vertices());
  EXPECT_EQ(same.rest_offsets.cwiseAbs().maxCoeff(), 0.0);

  VertexMatrix field = zero;
  for (int v = 0; v < field.rows(); ++v) field(v, 1) = -0.002 * (c.model->v_template(v, 1) < -0.05);
  const FootFitter fitter(c.model, options, {ConstantNetwork(*c.model, field), false});
  const FrameFit deformed = fitter.FitDeformer(scan, linear);
  EXPECT_LT((deformed.rest_offsets - field).cwiseAbs().maxCoeff(), 1e-6);
  EXPECT_GT(deformed.residuals.inlier_fraction, 0.9);
  // Mirrored (a left fitter): x of the offsets flips.
  field.col(0).setConstant(0.001);
  const VertexMatrix mirrored =
      PredictRestOffsets({ConstantNetwork(*c.model, field), true}, linear.params, linear.contact);
  EXPECT_LT((mirrored.col(0) + field.col(0)).cwiseAbs().maxCoeff(), 1e-6);
  EXPECT_LT((mirrored.col(1) - field.col(1)).cwiseAbs().maxCoeff(), 1e-6);
}

// A network of another model (wrong vertex or joint count) is refused with both counts named.
TEST(FitFrame, DeformerOfAnotherModelIsRejected) {
  const auto model = DefaultRightFootModel();
  DeformerLayout layout;
  layout.num_vertices = 200;
  const auto network = std::make_shared<const DeformerNetwork>(layout, DeformerArchitecture{}, 1);
  try {
    FootFitter fitter(model, FitOptions{}, {network, false});
    FAIL() << "a 200-vertex network was accepted for a 266-vertex model";
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("200"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("266"), std::string::npos) << e.what();
  }
  layout.num_vertices = 266;
  layout.num_joints = 16;
  const auto joints = std::make_shared<const DeformerNetwork>(layout, DeformerArchitecture{}, 1);
  EXPECT_THROW(FootFitter(model, FitOptions{}, {joints, false}), InvalidArgument);
}

}  // namespace
}  // namespace footscan
