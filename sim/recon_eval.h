// Evaluation of reconstructed meshes against the simulator's ground truth (issue 8's targets):
//
//   accuracy      distance from the scan to the true surface: area-uniform samples of the
//                 scan, their distance to the true (deformed, fine) mesh; median, 95th
//                 percentile, mean, in millimetres.
//   completeness  share of the true surface within `completeness_threshold_m` (1 mm) of the
//                 scan: area-uniform samples of the true mesh, their distance to the scan,
//                 overall and on the sole.
//   sole          the true surface facing down (outward normal n_z <= sole_max_normal_z) and
//                 below sole_max_height_m (20 mm): the plantar surface the cameras under the
//                 glass see, toes included, the sides of the foot not.
//   contact       where the true foot touches the glass (the truth's fine contact labels), the
//                 height of the scan there: at every true contact vertex (x, y, 0) a ray cast
//                 up from below the glass finds the scan's lowest surface (where it finds none,
//                 the scan point closest to the vertex); median, 95th percentile and max of |z|
//                 and the mean signed z, mm. Distances are exact (recon/mesh_distance.h).
//                 Broken down by each contact vertex's distance from the contact rim (in x-y,
//                 to the nearest fine vertex near the glass that is not in contact): where the
//                 sole lifts off, the error is largest.
//   band          only the foot is measured: scan and true-surface samples up to a height, by
//                 default per frame the lowest point of the true foot's leg cut (the model's
//                 surface ends there; above it is the simulated shank, sim/subjects.h), lowered
//                 to the scan's cap height (its record's cap_height_m) less cap_margin_m when
//                 the scan was cut and capped lower; or a fixed max_height_m. Distances are to
//                 the whole surface on the other side (foot and shank; the whole scan), so
//                 nothing near the band's top is penalised for what lies above it.
//   height bands  accuracy and completeness of all samples between given heights (the shank
//                 and the scan above the band included: where the error is).
// Statistics over several frames pool the samples of all frames (so frames weigh by area).
// docs/reconstruction.md describes the definitions and the measured figures.
#pragma once

#include <nlohmann/json.hpp>

#include <filesystem>
#include <limits>
#include <string>
#include <vector>

#include "core/mesh.h"
#include "core/types.h"
#include "sim/ground_truth.h"

namespace footscan {

struct ReconEvalOptions {
  double sample_spacing_m = 0.0005;         // surface sampling: one sample per spacing^2, > 0
  double completeness_threshold_m = 0.001;  // a true sample is covered within this, > 0
  double sole_max_height_m = 0.020;         // sole: below this height, metres, > 0
  double sole_max_normal_z = -0.5;          // sole: outward normal z at most this, [-1, 0]
  uint64_t seed = 1;                        // sample positions (deterministic)
  double max_height_m = std::numeric_limits<double>::quiet_NaN();  // top of the measured band,
                                 // metres; NaN: per frame (the foot's leg cut, see above)
  double cap_margin_m = 0.002;   // the band ends this far below a scan's cap, metres, >= 0
  std::vector<double> height_bands_m = {0.0, 0.005, 0.02, 0.05, 0.1, 0.15, 0.2, 0.25};
                                 // edges of the breakdown by height, metres, increasing
  std::vector<double> rim_bands_m = {0.0, 0.001, 0.002, 0.004, 0.008, 1.0};
                                 // edges of the contact breakdown by distance from the
                                 // contact rim, metres, increasing

  void Check() const;  // throws InvalidArgument naming the field
};

// Distances of the samples of one frame (metres), kept so frames can be pooled.
struct FrameEvalSamples {
  double completeness_threshold_m = 0.001;  // from the options it was evaluated with
  std::vector<double> scan_to_truth;       // one per scan sample
  std::vector<double> truth_to_scan;       // one per true-surface sample
  std::vector<double> sole_truth_to_scan;  // the sole's subset
  std::vector<double> contact_height;      // signed z of the scan at each true contact vertex
  std::vector<double> contact_rim_distance;  // x-y distance of each from the contact rim, metres
  std::vector<double> rim_bands_m;         // from the options
  std::vector<float> scan_z;               // height of each scan sample, metres
  std::vector<float> truth_z;              // height of each true-surface sample, metres
  std::vector<double> height_bands_m;      // from the options
  double max_height_m = 0.0;               // top of the measured band (samples z <= this)
};

// Accuracy and completeness of the samples between two heights (where the error is).
struct HeightBandStats {
  double z_min_mm = 0.0;
  double z_max_mm = 0.0;
  size_t num_scan_samples = 0;
  size_t num_truth_samples = 0;
  double accuracy_median_mm = 0.0;
  double accuracy_p95_mm = 0.0;
  double completeness = 0.0;  // fraction in [0, 1]
};

// Contact height of the true contact vertices between two distances from the contact rim.
struct RimBandStats {
  double rim_min_mm = 0.0;
  double rim_max_mm = 0.0;
  size_t num_vertices = 0;
  double height_median_mm = 0.0;  // of |z|
  double height_p95_mm = 0.0;     // of |z|
  double height_mean_mm = 0.0;    // signed
};

// Statistics of one frame or of several pooled.
struct ReconEvalStats {
  size_t num_scan_samples = 0;
  size_t num_truth_samples = 0;
  size_t num_sole_samples = 0;
  size_t num_contact_vertices = 0;
  double accuracy_median_mm = 0.0;
  double accuracy_p95_mm = 0.0;
  double accuracy_mean_mm = 0.0;
  double completeness = 0.0;       // fraction in [0, 1]
  double completeness_sole = 0.0;  // fraction in [0, 1]
  double sole_distance_median_mm = 0.0;  // true sole samples to the scan
  double contact_height_median_mm = 0.0;  // of |z|
  double contact_height_p95_mm = 0.0;     // of |z|
  double contact_height_max_mm = 0.0;     // of |z|
  double contact_height_mean_mm = 0.0;    // signed: > 0 above the glass
  std::vector<HeightBandStats> height_bands;  // by the height of the samples
  std::vector<RimBandStats> rim_bands;        // contact height by distance from the rim

  static ReconEvalStats From(const std::vector<const FrameEvalSamples*>& frames);
  nlohmann::json ToJson() const;
};

// Evaluates one scan (world frame, metres) against a frameset's truth (foot and shank,
// TrueSurface); `scan_cap_height_m` is where the scan was cut and capped (NaN: not cut).
FrameEvalSamples EvaluateScan(const TriMesh& scan, const TruthFrameset& truth,
                              const ReconEvalOptions& options = {},
                              double scan_cap_height_m = std::numeric_limits<double>::quiet_NaN());

// The lowest point of the true foot's leg cut (its fine mesh's boundary loop), metres.
double FootTopHeight(const TruthFrameset& truth);
// The top of the measured band for a frame (see "band" above).
double EvalMaxHeight(const TruthFrameset& truth, const ReconEvalOptions& options,
                     double scan_cap_height_m);

struct FrameEval {
  frameset_id_t frameset = 0;
  double max_height_m = 0.0;  // top of the measured band
  double scan_cap_height_m = std::numeric_limits<double>::quiet_NaN();  // NaN: not cut
  ReconEvalStats stats;
};

struct ReconEval {
  std::vector<FrameEval> frames;  // every reconstructed frame with a truth
  ReconEvalStats overall;         // all frames pooled
  size_t num_failed_frames = 0;   // frames the reconstruction recorded as failed
  std::vector<frameset_id_t> frames_without_truth;

  nlohmann::json ToJson() const;
  std::string Report() const;  // a table for people, millimetres and percent, and the
                               // pooled breakdown by height
};

// Evaluates a reconstruction output folder (docs/formats.md, "Reconstruction output") against
// a simulator truth folder: every frame whose summary says "ok". Throws NotFound when the
// folder has no frame summaries, ParseError for malformed files.
ReconEval EvaluateReconOutput(const std::filesystem::path& recon_dir,
                              const std::filesystem::path& truth_dir,
                              const ReconEvalOptions& options = {});

}  // namespace footscan
