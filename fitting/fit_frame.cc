#include "fitting/fit_frame.h"

#include <string>

#include "core/error.h"
#include "core/logging.h"
#include "core/options.h"

namespace footscan {

void FitOptions::Check() const {
  OptionChecker check("FitOptions");
  check.GreaterEqual("num_betas", num_betas, -1);
  check.InRange("surface_levels", surface_levels, 0, 3);
  check.GreaterEqual("max_outer_iterations", max_outer_iterations, 1);
  check.GreaterEqual("max_solver_iterations", max_solver_iterations, 1);
  check.GreaterEqual("max_scan_points", max_scan_points, 10);
  check.GreaterEqual("max_model_points", max_model_points, 0);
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

FootFitter::FootFitter(std::shared_ptr<const SuprModel> model, const FitOptions& options)
    : model_(std::move(model)), options_(options) {
  if (!model_) throw InvalidArgument("FootFitter: no model");
  options_.Check();
  CheckFootModel(*model_);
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

FrameFit FootFitter::Fit(const PreparedScan& scan, const FootFitParams& start,
                         const FootFitParams* previous) const {
  std::vector<FrameFit> fits = FitFrames({&scan}, {start}, previous, options_.fit_shape);
  return std::move(fits[0]);
}

std::vector<FrameFit> FootFitter::FitShared(const std::vector<const PreparedScan*>& scans,
                                            std::vector<FootFitParams> starts) const {
  return FitFrames(scans, std::move(starts), nullptr, true);
}

}  // namespace footscan
