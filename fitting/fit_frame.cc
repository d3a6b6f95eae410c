#include "fitting/fit_frame.h"

#include <algorithm>
#include <span>
#include <string>

#include "core/error.h"
#include "core/logging.h"
#include "core/options.h"
#include "fitting/foot_model_builder.h"
#include "fitting/supr_io.h"

namespace footscan {

void FitOptions::Check() const {
  OptionChecker check("FitOptions");
  check.GreaterEqual("num_betas", num_betas, -1);
  check.InRange("surface_levels", surface_levels, 0, 3);
  check.GreaterEqual("max_outer_iterations", max_outer_iterations, 1);
  check.GreaterEqual("max_solver_iterations", max_solver_iterations, 1);
  check.GreaterEqual("max_scan_points", max_scan_points, 10);
  check.GreaterEqual("max_model_points", max_model_points, 0);
  check.Greater("scan_top_m", scan_top_m, 0.0);
  check.Greater("data_sigma_m", data_sigma_m, 0.0);
  check.Greater("robust_scale_m", robust_scale_m, 0.0);
  check.Greater("max_correspondence_m", max_correspondence_m, 0.0);
  check.GreaterEqual("model_to_scan_weight", model_to_scan_weight, 0.0);
  check.GreaterEqual("glass_weight", glass_weight, 0.0);
  check.GreaterEqual("shape_prior_weight", shape_prior_weight, 0.0);
  check.GreaterEqual("pose_prior_weight", pose_prior_weight, 0.0);
  check.GreaterEqual("joint_limit_weight", joint_limit_weight, 0.0);
  check.GreaterEqual("temporal_weight", temporal_weight, 0.0);
  check.Greater("convergence_m", convergence_m, 0.0);
  check.GreaterEqual("deformer_iterations", deformer_iterations, 1);
  check.GreaterEqual("deformer_outer_iterations", deformer_outer_iterations, 1);
  check.Greater("deformer_max_offset_m", deformer_max_offset_m, 0.0);
  check.GreaterEqual("deformer_accept_tolerance_m", deformer_accept_tolerance_m, 0.0);
  check.Greater("deformer_residual_cap_m", deformer_residual_cap_m, 0.0);
  contact.Check();
}

nlohmann::json FitResiduals::ToJson() const {
  return {{"scan_to_model_rms_m", scan_to_model_rms_m},
          {"scan_to_model_mean_m", scan_to_model_mean_m},
          {"model_to_scan_rms_m", model_to_scan_rms_m},
          {"inlier_fraction", inlier_fraction},
          {"below_glass_max_m", below_glass_max_m},
          {"num_scan_points", num_scan_points},
          {"num_model_points", num_model_points},
          {"final_cost", final_cost},
          {"outer_iterations", outer_iterations},
          {"solver_iterations", solver_iterations}};
}

void CheckFootModel(const SuprModel& model) {
  const std::string name = "model '" + model.name + "'";
  if (model.num_joints() != 13) {
    throw InvalidArgument(name + " has " + std::to_string(model.num_joints()) +
                          " joints: not a SUPR-Foot model (13 joints: root, ankle, ball and "
                          "five toes of two joints); convert or build a foot model");
  }
  if (!model.joint_names.empty()) {
    bool ankle = false;
    for (const std::string& joint : model.joint_names) {
      ankle = ankle || joint.find("ankle") != std::string::npos;
    }
    if (!ankle) {
      throw InvalidArgument(name + ": no joint is named after the ankle (joint 1 is '" +
                            model.joint_names[1] + "'): not a SUPR-Foot model");
    }
  }
  if (model.num_vertices() < 50 || model.num_faces() < 50) {
    throw InvalidArgument(name + " has " + std::to_string(model.num_vertices()) +
                          " vertices: too few for a foot model");
  }
}

FootFitter::FootFitter(std::shared_ptr<const SuprModel> model, const FitOptions& options,
                       DeformerStage deformer)
    : model_(std::move(model)), options_(options), deformer_(std::move(deformer)) {
  if (!model_) throw InvalidArgument("FootFitter: no model");
  options_.Check();
  CheckFootModel(*model_);
  if (deformer_.network) deformer_.network->CheckMatches(*model_, "the deformation network");
  if (options_.num_betas < 0) options_.num_betas = model_->num_shape_coeffs();
  if (options_.num_betas > model_->num_shape_coeffs()) {
    throw InvalidArgument("FitOptions::num_betas = " + std::to_string(options_.num_betas) +
                          ": the model '" + model_->name + "' has only " +
                          std::to_string(model_->num_shape_coeffs()) + " shape coefficients");
  }
  evaluator_ = std::make_shared<SuprEvaluator>(*model_);
  surface_ = BuildLoopSubdivision(model_->faces, model_->num_vertices(), options_.surface_levels);
  DefaultJointLimits(*model_, &limit_low_, &limit_high_);
}

VertexMatrix PredictRestOffsets(const DeformerStage& deformer, const FootFitParams& params,
                                const std::vector<uint8_t>& contact, double max_offset_m) {
  if (!deformer.network) throw InvalidArgument("PredictRestOffsets: no deformation network");
  if (!(max_offset_m > 0.0)) throw InvalidArgument("PredictRestOffsets: max_offset_m must be > 0");
  Eigen::VectorXd pose = params.ModelParams().pose;
  if (deformer.mirrored) {  // into the right foot's pose: (theta_x, -theta_y, -theta_z)
    for (Eigen::Index j = 0; 3 * j < pose.size(); ++j) pose.segment<2>(3 * j + 1) *= -1.0;
  }
  VertexMatrix offsets = deformer.network->PredictOffsets(
      std::span<const double>(pose.data(), static_cast<size_t>(pose.size())),
      std::span<const double>(params.betas.data(), static_cast<size_t>(params.betas.size())),
      std::span<const uint8_t>(contact));
  if (deformer.mirrored) offsets.col(0) *= -1.0;
  for (Eigen::Index v = 0; v < offsets.rows(); ++v) {
    const double length = offsets.row(v).norm();
    if (length > max_offset_m) offsets.row(v) *= max_offset_m / length;
  }
  return offsets;
}

double ScanDataResidual(const PreparedScan& scan, const VertexMatrix& surface_vertices,
                        const FaceMatrix& faces, double cap_m) {
  if (scan.sample.empty()) throw InvalidArgument("ScanDataResidual: the scan has no data points");
  const MeshClosestPoint closest(surface_vertices, faces, 4);
  double sum = 0.0;
  for (int i : scan.sample) {
    sum += std::min(cap_m, closest.Query(scan.vertices.row(i).transpose()).distance);
  }
  return sum / static_cast<double>(scan.sample.size());
}

FrameFit FootFitter::Fit(const PreparedScan& scan, const FootFitParams& start,
                         const FootFitParams* previous) const {
  std::vector<FrameFit> fits = FitFrames({&scan}, {start}, previous, options_.fit_shape);
  if (!deformer_.network) return std::move(fits[0]);
  return FitDeformer(scan, fits[0], previous);
}

FrameFit FootFitter::FitDeformer(const PreparedScan& scan, const FrameFit& linear,
                                 const FootFitParams* previous) const {
  if (!deformer_.network) throw InvalidArgument("FootFitter::FitDeformer: no deformer");
  // Offsets from the current pose and contact, then a refit of pose and placement with the
  // shape fixed (the network was trained on the linear fits' shapes).
  // The contact vector is the labelling rule's on the linear (offset-free) model at the
  // current pose, as in the training samples (docs/fitting.md: the rule is calibrated for the
  // linear model, whose sole sinks below the glass where the real one is pressed flat).
  FrameFit current = linear;
  std::vector<uint8_t> contact = linear.contact;
  double seconds = linear.seconds;
  for (int k = 0; k < options_.deformer_iterations; ++k) {
    const VertexMatrix offsets = PredictRestOffsets(deformer_, current.params, contact,
                                                    options_.deformer_max_offset_m);
    std::vector<FrameFit> fits = FitFrames({&scan}, {current.params}, previous, false, &offsets,
                                           options_.deformer_outer_iterations);
    seconds += fits[0].seconds;
    current = std::move(fits[0]);
    current.rest_offsets = offsets;
    contact = TransferContact(FootWorldVertices(*evaluator_, current.params), scan.vertices,
                              scan.contact.labels, options_.contact);
  }
  current.contact = contact;
  // Keep the refit only when the scan agrees (robust residual, same scan points).
  const double cap = options_.deformer_residual_cap_m;
  const double linear_residual =
      ScanDataResidual(scan, linear.surface_vertices, surface_.fine_faces, cap);
  const double deformer_residual =
      ScanDataResidual(scan, current.surface_vertices, surface_.fine_faces, cap);
  const bool accepted = deformer_residual <= linear_residual + options_.deformer_accept_tolerance_m;
  if (!accepted) {
    FOOTSCAN_LOG_DEBUG("fitting",
                       "deformer refit rejected: robust scan residual {:.3f} mm, linear {:.3f} mm",
                       deformer_residual * 1e3, linear_residual * 1e3);
    current = linear;
    current.rest_offsets.resize(0, 3);
  }
  current.deformer_accepted = accepted;
  current.linear_data_residual_m = linear_residual;
  current.deformer_data_residual_m = deformer_residual;
  current.seconds = seconds;
  current.linear = std::make_shared<const FrameFit>(linear);
  return current;
}

std::vector<FrameFit> FootFitter::FitShared(const std::vector<const PreparedScan*>& scans,
                                            std::vector<FootFitParams> starts) const {
  return FitFrames(scans, std::move(starts), nullptr, true);
}

std::shared_ptr<const SuprModel> LoadRightFootModel(const std::string& file) {
  if (file.empty()) return std::make_shared<const SuprModel>(BuildFootModel().model);
  SuprModel model = LoadSuprModel(file);
  CheckFootModel(model);
  const bool left = !model.joint_names.empty() && model.joint_names[0].rfind("left", 0) == 0;
  if (left) model = MirrorFootModel(model);
  return std::make_shared<const SuprModel>(std::move(model));
}

}  // namespace footscan
