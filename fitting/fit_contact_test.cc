// The fitted model's contact vector against the simulator's truth on toe-curl frames of a
// left foot (the demo's subject). The truth marks a model vertex in contact where the rigid
// model penetrates the glass; the curled toes' coarse tips do while their smooth surface (and
// so the scan) stays 1-2 mm above it, 20-40 mm from any scan contact: the transfer labels
// fitted vertices 0.2 mm or more below the glass as in contact (docs/fitting.md).
#include <gtest/gtest.h>

#include <iostream>

#include "fitting/contact_labels.h"
#include "fitting/fit_frame.h"
#include "sim/fit_eval_scan.h"

namespace footscan {
namespace {

TEST(FitContact, ToeCurlContactMatchesTheTruth) {
  SubjectOptions subject_options;
  subject_options.side = FootSide::kLeft;
  subject_options.seed = 5;
  subject_options.num_betas = 8;
  const Subject subject = MakeSubject(subject_options);
  MotionOptions motion;
  motion.type = MotionType::kToeCurl;
  motion.seed = 5;
  FitOptions options;
  options.num_betas = -1;
  const FootFitter fitter(subject.model, options);
  for (double t : {7.0 / 60, 8.0 / 60}) {  // the demo's framesets 1 and 2
    SimulatedScanOptions scan_options;
    scan_options.seed = 5;
    const SimulatedScanFrame data = SimulateScanFrame(subject, EvaluateMotion(motion, t), scan_options);
    const PreparedScan scan = PrepareScan(data.scan.vertices, data.scan.faces, fitter.options());
    const FrameFit fit = fitter.Fit(scan, fitter.Initialize(scan));
    const std::vector<uint8_t>& truth = data.frame.deformation.coarse_contact;
    const double iou = ContactIoU(fit.contact, truth);
    // The former rule: only vertices near the scan's contact (penetration ignored).
    ContactLabelOptions near_only = options.contact;
    near_only.penetration_contact_m = 1.0;
    const double near_iou = ContactIoU(
        TransferContact(fit.model_vertices, scan.vertices, scan.contact.labels, near_only), truth);
    std::cout << "t = " << t << " s: contact IoU " << iou << " (near scan contact only "
              << near_iou << ")\n";
    EXPECT_GE(iou, 0.9) << t;
  }
}

}  // namespace
}  // namespace footscan
