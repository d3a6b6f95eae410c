// Training targets of the deformation network (paper 3.3): what the linear model misses.
//
// 1. Registration. The fitted linear model's smooth surface (the Loop surface the fit's data
//    terms use: every surface point s = sum_k a_sk x_k a fixed combination of coarse vertices)
//    is moved onto the scan by per-coarse-vertex offsets d (V x 3, world): a sparse linear
//    least-squares problem per ICP round,
//      min_d  (1/N) sum_i w_i (n_i . (sum_k a_ik (x_k + d_k) - p_i))^2        point-to-plane data,
//             + lambda (1/E) sum_(j,k) in edges |d_j - d_k|^2                  membrane smoothness,
//             + mu (1/V) sum_k |d_k|^2                                         damping,
//    with rows in both directions (scan points to their closest surface point, with the scan
//    normal; surface vertices below the scan's top to their nearest scan point) and IRLS
//    weights w_i = 1 / (1 + (e_i / c)^2) (Cauchy) against outliers. Where the scan sees nothing
//    (holes, above the top cut) the offsets fall to zero smoothly.
// 2. Rest pose. A model vertex is x_v = R W (T_v v_posed_v) + t (SUPR-FORMAT.md step 7, T_v =
//    sum_i w_vi A_i); adding delta_v to v_posed moves it by R W B_v delta_v (B_v the 3x3 of T_v),
//    so the rest-pose target is delta_v = B_v^-1 (R W)^T d_v: the pose correctives stay in the
//    linear part, the network learns the rest (Eq. 6).
// 3. Left feet. The network belongs to the right-foot model; a left foot's sample is mirrored
//    into it (pose (theta_x, -theta_y, -theta_z) per joint, offsets x -> -x; the left model is
//    MirrorFootModel of the right, same vertex order).
//
// BuildDeformerDataset reads fit runs (`footscan fit` output: fit.json, frame records and the
// scans of the reconstruction folder named in fit.json's info) into a DeformerDataset.
#pragma once

#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "core/mesh.h"
#include "fitting/deformer_training.h"
#include "fitting/fit_frame.h"
#include "fitting/subdivision.h"
#include "fitting/supr_forward.h"

namespace footscan {

struct RegistrationOptions {
  int iterations = 6;                  // ICP rounds (correspondences, then one solve), >= 1
  int max_scan_points = 4000;          // scan -> surface rows (strided subsample), >= 10
  int max_surface_points = 2000;       // surface -> scan rows, >= 0
  double max_correspondence_m = 0.012;  // farther pairs are dropped, metres, > 0
  double robust_scale_m = 0.002;       // Cauchy c of the IRLS weights, metres, > 0
  double smoothness_weight = 0.05;     // lambda (membrane over the coarse edges), >= 0
  double damping_weight = 0.01;        // mu, > 0 (keeps the system definite)
  double top_margin_m = 0.005;         // no surface -> scan rows this close to the scan's top

  void Check() const;  // throws InvalidArgument naming the field
};

struct Registration {
  VertexMatrix offsets;           // d: V x 3, world, metres
  VertexMatrix model_vertices;    // fitted + d (world)
  VertexMatrix surface_vertices;  // their Loop surface (world)
  double scan_rms_before_m = 0;   // scan points to the fitted surface
  double scan_rms_after_m = 0;    // scan points to the registered surface
  int num_rows = 0;               // data rows of the last round
};

// Registers the scan in the model's topology (coarse faces `model_faces`, their Loop surface
// `surface`), starting from the fitted model vertices (world). Throws InvalidArgument for
// mismatched sizes or a scan without normals.
Registration RegisterScan(const SubdivisionMap& surface, const FaceMatrix& model_faces,
                          const VertexMatrix& model_vertices, const PreparedScan& scan,
                          const RegistrationOptions& options = {});

// delta_v = B_v^-1 (R W)^T d_v: world offsets of the model vertices to rest-pose offsets of the
// fit's parameters (the model of `evaluator`, its own frame). Throws NumericalError for a
// singular skinning matrix.
VertexMatrix RestPoseOffsets(const SuprModel& model, const SuprEvaluator& evaluator,
                             const FootFitParams& params, const VertexMatrix& world_offsets);

// One frame's sample in the right-foot network's terms.
struct DeformerSample {
  Eigen::VectorXd pose;           // 3J axis-angle of the right foot (mirrored for a left one)
  Eigen::VectorXd betas;          // the fit's betas
  std::vector<uint8_t> contact;   // the linear fit's contact vector
  VertexMatrix rest_offsets;      // V x 3 target, right-foot rest frame, metres
  Registration registration;
};

struct DeformerTargetOptions {
  RegistrationOptions registration;
  FitOptions fit;   // the scan preparation (normals, contact labels) as the fit had it
  int num_shape = 2;  // betas in the network input (SUPR-Foot: 2), >= 0
  void Check() const;
};

// The sample of one linear fit of a scan: registration, rest-pose offsets, mirrored into the
// right foot when `mirrored` (the fitter's model is the left one).
DeformerSample MakeDeformerSample(const FootFitter& fitter, bool mirrored,
                                  const PreparedScan& scan, const FootFitParams& params,
                                  const std::vector<uint8_t>& contact,
                                  const DeformerTargetOptions& options = {});

// Collects samples into a dataset (inputs packed as DeformerNetwork::PackInput does).
class DeformerDatasetBuilder {
 public:
  DeformerDatasetBuilder(const SuprModel& right_model, int num_shape = 2);
  // `group`: the sequence the sample belongs to (held out whole in validation).
  void Add(const std::string& group, const DeformerSample& sample);
  int num_samples() const { return static_cast<int>(inputs_.size()); }
  DeformerDataset Build() const;

 private:
  DeformerLayout layout_;
  std::unique_ptr<DeformerNetwork> packer_;  // PackInput only
  std::vector<std::vector<float>> inputs_, targets_;
  std::vector<int> groups_;
  std::vector<std::string> group_names_;
};

struct DeformerDatasetSummary {
  int num_runs = 0, num_frames = 0, num_samples = 0, num_skipped = 0;
  double mean_scan_rms_before_m = 0, mean_scan_rms_after_m = 0;  // registration
  double mean_offset_m = 0, max_offset_m = 0;                    // |rest offsets|
  double seconds = 0;
  std::vector<std::string> notes;  // skipped frames and why
  nlohmann::json ToJson() const;
};

// Reads fit runs (folders written by FitSequence) into a dataset for the right-foot model
// `right_model`: one group per run. Frames that failed are skipped; a run whose fit.json or
// reconstruction folder is missing or malformed is an error naming the file.
DeformerDataset BuildDeformerDataset(const std::vector<std::filesystem::path>& fit_dirs,
                                     std::shared_ptr<const SuprModel> right_model,
                                     const DeformerTargetOptions& options = {},
                                     DeformerDatasetSummary* summary = nullptr);

}  // namespace footscan
