// Fitting the SUPR-Foot linear model to one scan (a reconstructed frame: world frame, metres,
// glass top at z = 0) in an ICP-style loop:
//   1. correspondences on the current model: scan -> model surface (closest point on the
//      surface triangles, point-to-plane with the surface normal) and model surface -> scan
//      (closest scan vertex, point-to-plane with the scan normal), KD-trees from nanoflann;
//      the contact vector from the scan's contact labels (contact_labels.h);
//   2. a Ceres problem over rotation, translation, the non-root joints' pose and the shape
//      coefficients: the data rows robustified (Cauchy), a glass row per model vertex outside
//      the contact keeping it from passing below the glass top, a shape prior, a pose prior,
//      soft joint limits and (in sequences) temporal smoothness to the previous frame;
//   3. repeat until the parameters stop moving.
// The data terms use the model's surface: its own triangles (surface_levels = 0, right for a
// real SUPR-Foot whose vertices sit on the skin) or its Loop-subdivided smooth companion
// (the default 2: the project's model is defined with it, see docs/foot-model.md), every
// surface point a fixed linear combination of model vertices.
//
// InitializeFootFit places the mean foot on the glass from the scan alone: the heel-to-toe
// axis is the principal axis of the scan's low points, the heel the end with the leg above it.
//
// The deformer stage (optional, paper 3.3 Eq. 6): after the linear fit converges, the
// deformation network predicts rest-pose offsets from the fit's pose, first betas and contact
// vector; they are added to v_posed before skinning and the pose is refitted with the shape
// fixed. The offsets are constants within a Ceres solve and recomputed (pose and contact of
// the current fit) before each of the `deformer_iterations` refits.
// The refit is kept only when it explains the scan at least as well as the linear fit
// (ScanDataResidual, within deformer_accept_tolerance_m); otherwise the linear fit stands, so
// the network cannot make a fit worse in the data's eyes. Predicted offsets are bounded
// (deformer_max_offset_m per vertex).
#pragma once

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/mesh.h"
#include "fitting/closest_point.h"
#include "fitting/contact_labels.h"
#include "fitting/deformer_network.h"
#include "fitting/fit_costs.h"
#include "fitting/foot_model_builder.h"
#include "fitting/subdivision.h"
#include "fitting/supr_model.h"

namespace footscan {

struct FitOptions {
  int num_betas = 10;              // shape coefficients fitted, [0, model's B]; -1: all B
  int surface_levels = 2;          // Loop levels of the model surface of the data terms, [0, 3]
  int max_outer_iterations = 8;    // correspondence updates, >= 1
  int max_solver_iterations = 8;   // Ceres iterations per update, >= 1
  int max_scan_points = 1500;      // scan -> model rows (a fixed subsample), >= 10
  double scan_top_m = 0.11;         // scan vertices above this world height are the leg, which
                                   // the foot model (cut at the ankle, ~0.10 m) does not
                                   // describe: they are dropped, metres, > 0 (inf: keep all)
  int max_model_points = 800;      // model -> scan rows (surface vertices), >= 0
  double data_sigma_m = 0.001;     // data residual unit, metres, > 0
  double robust_scale_m = 0.004;   // Cauchy scale c, metres, > 0
  double max_correspondence_m = 0.03;  // correspondences farther apart are dropped, > 0
  double model_to_scan_weight = 0.5;   // relative weight of the model -> scan rows, >= 0
  double glass_weight = 3.0;       // glass rows (per vertex, unit data_sigma_m), >= 0
  double shape_prior_weight = 0.05;  // w in w^2 |beta|^2 (unit-variance coefficients), >= 0
  double pose_prior_weight = 0.02;   // w in w^2 |theta|^2, per radian, >= 0
  double joint_limit_weight = 30.0;  // soft wall beyond the joint limits, per radian, >= 0
  double temporal_weight = 0.5;      // pull to the previous frame's pose, per radian, >= 0
  double convergence_m = 2e-5;       // stop when no vertex moved more than this, metres, > 0
  bool fit_shape = true;             // false: the betas stay as given (tracking)
  ContactLabelOptions contact;       // scan contact labels and their transfer to the model
  int deformer_iterations = 2;       // deformer stage: refits with recomputed offsets, >= 1
  int deformer_outer_iterations = 4;  // correspondence updates per refit, >= 1
  double deformer_max_offset_m = 0.015;  // bound on a predicted rest offset's length, metres,
                                         // > 0 (the simulator's largest deformation is ~10 mm)
  double deformer_accept_tolerance_m = 0.0;  // the refit is kept when its robust scan residual
                                             // is at most the linear fit's plus this, metres, >= 0
  double deformer_residual_cap_m = 0.005;    // distances capped at this in that residual, > 0

  void Check() const;  // throws InvalidArgument naming the field
};

// Quality of a fit, from the final correspondences.
struct FitResiduals {
  double scan_to_model_rms_m = 0;    // scan points to the model surface
  double scan_to_model_mean_m = 0;
  double model_to_scan_rms_m = 0;    // model surface vertices to the nearest scan point
  double inlier_fraction = 0;        // scan points within 5 mm of the model surface
  double below_glass_max_m = 0;      // deepest model vertex below the glass outside contact
  int num_scan_points = 0;
  int num_model_points = 0;
  double final_cost = 0;
  int outer_iterations = 0;
  int solver_iterations = 0;
  nlohmann::json ToJson() const;
};

struct FrameFit {
  FootFitParams params;
  VertexMatrix model_vertices;     // V x 3 world
  VertexMatrix surface_vertices;   // the model surface (S x 3 world)
  std::vector<uint8_t> contact;    // the model's contact vector (V)
  ScanContact scan_contact;        // the scan's labels
  FitResiduals residuals;
  double seconds = 0;
  // Deformer stage only: the network's rest-pose offsets of the final refit (V x 3, metres,
  // the fitter's model frame; empty for a linear fit) and the linear-only fit it started from.
  // When the refit explains the scan worse than the linear fit (robust residual below), the
  // linear fit is kept: this fit is then a copy of `linear`, rest_offsets is empty and
  // deformer_accepted false.
  VertexMatrix rest_offsets;
  std::shared_ptr<const FrameFit> linear;
  bool deformer_accepted = false;        // the network's refit was kept
  double linear_data_residual_m = 0.0;   // robust scan residual (ScanDataResidual) of `linear`
  double deformer_data_residual_m = 0.0;  // the same of the network's refit (kept or not)
};

// The deformation network of the deformer stage. The network belongs to the right-foot model;
// `mirrored`: the fitter's model is its mirror (a left foot), so poses are mirrored into the
// network ((theta_x, -theta_y, -theta_z) per joint) and offsets back (x -> -x).
struct DeformerStage {
  std::shared_ptr<const DeformerNetwork> network;  // null: linear fit only
  bool mirrored = false;
};

// The network's rest-pose offsets (V x 3, metres, the model frame of `params`) for a fit's
// parameters and contact vector; a vertex's offset longer than `max_offset_m` is shortened to
// it (an input unlike the training data cannot move the surface arbitrarily far).
VertexMatrix PredictRestOffsets(const DeformerStage& deformer, const FootFitParams& params,
                                const std::vector<uint8_t>& contact,
                                double max_offset_m = 0.015);

// A scan prepared once per frame: normals, KD-tree, contact labels, the data subsample.
struct PreparedScan {
  VertexMatrix vertices;
  FaceMatrix faces;
  VertexMatrix normals;
  std::shared_ptr<const PointKdTree> tree;
  ScanContact contact;
  std::vector<int> sample;  // scan vertices of the scan -> model rows
  double max_z_m = 0;       // top of the scan (the reconstruction's cut)
};
// Throws InvalidArgument for an empty scan or one without faces (normals are needed).
PreparedScan PrepareScan(const VertexMatrix& vertices, const FaceMatrix& faces,
                         const FitOptions& options);

// How well a model surface (S x 3 world, `faces`) explains a scan: the mean distance of the
// scan's data subsample to the surface, each distance capped at `cap_m` (holes, stray points
// and the open top count at most the cap), metres. The deformer stage's acceptance test.
double ScanDataResidual(const PreparedScan& scan, const VertexMatrix& surface_vertices,
                        const FaceMatrix& faces, double cap_m);

// A model ready for fitting: the forward-pass evaluator and the surface map.
class FootFitter {
 public:
  // Throws InvalidArgument when the model is not a foot model (13 joints: root, ankle, ball and
  // five toes of two joints; when names are present one of them names the ankle), or when the
  // deformer's network does not match the model (vertex or joint count).
  FootFitter(std::shared_ptr<const SuprModel> model, const FitOptions& options = {},
             DeformerStage deformer = {});

  const SuprModel& model() const { return *model_; }
  const FitOptions& options() const { return options_; }
  const DeformerStage& deformer() const { return deformer_; }
  const SuprEvaluator& evaluator() const { return *evaluator_; }
  const SubdivisionMap& surface() const { return surface_; }

  // The automatic first-frame placement (mean shape, rest pose). Throws InvalidArgument for an
  // empty scan and NumericalError when the scan has no sole on the glass or no elongated
  // footprint (not a foot).
  // `betas`: a known shape (sequences); otherwise beta_1 is set from the scan's length.
  FootFitParams Initialize(const PreparedScan& scan,
                           const Eigen::VectorXd* betas = nullptr) const;
  // Fits from `start`; `previous`: the previous frame's fit for temporal smoothness. Throws
  // NumericalError when the result does not explain the scan (not a foot). With a deformer the
  // linear fit is followed by the deformer stage (the result's `linear` holds the former).
  FrameFit Fit(const PreparedScan& scan, const FootFitParams& start,
               const FootFitParams* previous = nullptr) const;
  // The deformer stage alone, from a linear fit of the scan (requires a deformer).
  FrameFit FitDeformer(const PreparedScan& scan, const FrameFit& linear,
                       const FootFitParams* previous = nullptr) const;
  // Several scans with one shared shape (the sequence's shape estimate); the returned fits
  // share params.betas.
  std::vector<FrameFit> FitShared(const std::vector<const PreparedScan*>& scans,
                                  std::vector<FootFitParams> starts) const;

 private:
  struct Problem;
  std::vector<FrameFit> FitFrames(const std::vector<const PreparedScan*>& scans,
                                  std::vector<FootFitParams> starts,
                                  const FootFitParams* previous, bool fit_shape,
                                  const VertexMatrix* rest_offsets = nullptr,
                                  int max_outer_iterations = 0) const;
  void UpdateModel(Problem& problem) const;
  void UpdateCorrespondences(Problem& problem) const;
  FitResiduals MeasureResiduals(const Problem& problem) const;
  std::shared_ptr<const SuprModel> model_;
  std::shared_ptr<const SuprEvaluator> evaluator_;
  FitOptions options_;
  DeformerStage deformer_;
  SubdivisionMap surface_;
  Eigen::VectorXd limit_low_, limit_high_;
};

// Checks a model for the foot fit (see FootFitter); throws InvalidArgument naming the model.
void CheckFootModel(const SuprModel& model);

// The right-foot model every fit runs on: the built-in one for an empty `file`, else the file's
// (checked with CheckFootModel), mirrored when it is a left model (its root joint named left*).
std::shared_ptr<const SuprModel> LoadRightFootModel(const std::string& file);

}  // namespace footscan
