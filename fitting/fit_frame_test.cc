#include "fitting/fit_frame.h"

#include <gtest/gtest.h>

#include <iostream>

#include "core/error.h"
#include "fitting/foot_measurements.h"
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
  return {SimulateScanFrame(subject, EvaluateMotion(motion, time_s)), subject.model};
}

TEST(FitFrame, RightFootRockingWithinTargets) {
  const Case c = MakeCase(FootSide::kRight, 3, MotionType::kRocking, 0.4);
  const FootFitter fitter(c.model);
  const PreparedScan scan = PrepareScan(c.data.scan.vertices, c.data.scan.faces, fitter.options());
  const FootFitParams start = fitter.Initialize(scan);
  const FrameFit fit = fitter.Fit(scan, start);
  const VertexMatrix& truth = c.data.frame.deformation.fine_vertices;
  const FaceMatrix& faces = fitter.surface().fine_faces;
  const SurfaceError error =
      MeasureSurfaceError(fit.surface_vertices, truth, faces, c.data.frame.deformation.fine_contact);
  const double iou = ContactIoU(fit.contact, c.data.frame.deformation.coarse_contact);
  const FootMeasurements m_fit = MeasureFoot(fit.surface_vertices, faces);
  const FootMeasurements m_true = MeasureFoot(truth, faces);
  std::cout << "mean " << error.mean_m * 1e3 << " mm, p95 " << error.p95_m * 1e3
            << " mm, contact mean " << error.contact_mean_m * 1e3 << " mm, IoU " << iou
            << ", length " << (m_fit.foot_length_m - m_true.foot_length_m) * 1e3 << " ball "
            << (m_fit.ball_width_m - m_true.ball_width_m) * 1e3 << " heel "
            << (m_fit.heel_width_m - m_true.heel_width_m) * 1e3 << " mm, " << fit.seconds
            << " s, outer " << fit.residuals.outer_iterations << " solver "
            << fit.residuals.solver_iterations << "\n";
  EXPECT_LT(error.mean_m, 0.002);
  EXPECT_GE(iou, 0.9);
  EXPECT_NEAR(m_fit.foot_length_m, m_true.foot_length_m, 0.001);
  EXPECT_NEAR(m_fit.ball_width_m, m_true.ball_width_m, 0.001);
  EXPECT_NEAR(m_fit.heel_width_m, m_true.heel_width_m, 0.001);
}

}  // namespace
}  // namespace footscan
