#include "sim/recon_eval.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <map>
#include <random>

#include "core/error.h"
#include "core/mesh_io.h"
#include "core/options.h"
#include "core/parallel.h"
#include "recon/mesh_cap.h"
#include "recon/mesh_distance.h"
#include "recon/reconstruct_session.h"
#include "sim/subjects.h"

namespace footscan {

namespace {

// Area-uniform samples of a triangle mesh with their outward face normals.
struct SurfaceSamples {
  std::vector<Eigen::Vector3d> points;
  std::vector<Eigen::Vector3d> normals;
};

// Sign of the mesh's orientation: +1 when its face normals point out (positive signed volume
// about the centroid, divergence theorem), -1 otherwise.
double OrientationSign(const VertexMatrix& vertices, const FaceMatrix& faces) {
  const Eigen::RowVector3d centroid = vertices.colwise().mean();
  double volume = 0.0;
  for (Eigen::Index f = 0; f < faces.rows(); ++f) {
    const Eigen::Vector3d a = vertices.row(faces(f, 0)) - centroid;
    const Eigen::Vector3d b = vertices.row(faces(f, 1)) - centroid;
    const Eigen::Vector3d c = vertices.row(faces(f, 2)) - centroid;
    volume += a.dot(b.cross(c)) / 6.0;
  }
  return volume >= 0.0 ? 1.0 : -1.0;
}

// Every triangle gets floor(A / s^2) samples plus one with probability of the remainder, each
// uniform on the triangle (Osada et al. 2002, eq. 1: sqrt of the first variate).
SurfaceSamples SampleSurface(const VertexMatrix& vertices, const FaceMatrix& faces,
                             double spacing_m, uint64_t seed) {
  std::mt19937_64 random(seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  const double sign = OrientationSign(vertices, faces);
  const double per_area = 1.0 / (spacing_m * spacing_m);
  SurfaceSamples samples;
  for (Eigen::Index f = 0; f < faces.rows(); ++f) {
    const Eigen::Vector3d a = vertices.row(faces(f, 0));
    const Eigen::Vector3d b = vertices.row(faces(f, 1));
    const Eigen::Vector3d c = vertices.row(faces(f, 2));
    const Eigen::Vector3d cross = (b - a).cross(c - a);
    const double expected = 0.5 * cross.norm() * per_area;
    int count = static_cast<int>(expected);
    if (unit(random) < expected - count) ++count;
    if (count == 0) continue;
    const Eigen::Vector3d normal = sign * cross.normalized();
    for (int k = 0; k < count; ++k) {
      const double r1 = std::sqrt(unit(random)), r2 = unit(random);
      samples.points.push_back((1.0 - r1) * a + r1 * (1.0 - r2) * b + r1 * r2 * c);
      samples.normals.push_back(normal);
    }
  }
  return samples;
}

// Closest points on a mesh for many queries, in parallel (exact, recon/mesh_distance.h).
std::vector<Eigen::Vector3d> ClosestPoints(const MeshDistanceQuery& surface,
                                           const std::vector<Eigen::Vector3d>& queries) {
  std::vector<Eigen::Vector3d> closest(queries.size());
  ParallelFor(0, queries.size(), [&](size_t i) { closest[i] = surface.Closest(queries[i]).point; },
              256);
  return closest;
}

std::vector<double> Distances(const std::vector<Eigen::Vector3d>& points,
                              const std::vector<Eigen::Vector3d>& closest) {
  std::vector<double> distances(points.size());
  for (size_t i = 0; i < points.size(); ++i) distances[i] = (points[i] - closest[i]).norm();
  return distances;
}

// Height of the scan's lowest surface above each (x, y): a ray cast up from below the glass;
// where the scan has nothing above a point, the z of its closest point.
std::vector<double> ScanHeights(const MeshDistanceQuery& scan,
                                const std::vector<Eigen::Vector3d>& points) {
  constexpr double kStartBelowM = 0.01;
  std::vector<double> heights(points.size());
  ParallelFor(0, points.size(), [&](size_t i) {
    const Eigen::Vector3d origin(points[i].x(), points[i].y(), points[i].z() - kStartBelowM);
    const std::optional<MeshRayHit> hit = scan.Intersect(origin, Eigen::Vector3d::UnitZ());
    heights[i] = hit ? hit->point.z() : scan.Closest(points[i]).point.z();
  }, 64);
  return heights;
}

// The x-y distance of each contact vertex from the contact rim: to the nearest fine vertex
// below kRimVertexMaxZ that is not in contact (the sole lifting off; vertices higher up would
// include the dorsum, whose x-y projection covers the contact patches). Brute force in
// parallel: a few thousand contact vertices against the low part of the sole.
std::vector<double> RimDistances(const TruthFrameset& truth) {
  constexpr double kRimVertexMaxZ = 0.003;
  std::vector<Eigen::Vector2d> contact, free;
  for (size_t v = 0; v < truth.fine_contact.size(); ++v) {
    const Eigen::Vector3d p = truth.fine_vertices.row(static_cast<Eigen::Index>(v));
    if (truth.fine_contact[v]) {
      contact.push_back(p.head<2>());
    } else if (p.z() < kRimVertexMaxZ) {
      free.push_back(p.head<2>());
    }
  }
  std::vector<double> distance(contact.size(), std::numeric_limits<double>::infinity());
  ParallelFor(0, contact.size(), [&](size_t i) {
    double best = std::numeric_limits<double>::infinity();
    for (const Eigen::Vector2d& q : free) best = std::min(best, (q - contact[i]).squaredNorm());
    distance[i] = std::sqrt(best);
  }, 64);
  return distance;
}

// Linear interpolation between order statistics (NumPy's default percentile).
double Percentile(std::vector<double> values, double p) {
  if (values.empty()) return 0.0;
  std::sort(values.begin(), values.end());
  const double position = p * static_cast<double>(values.size() - 1);
  const size_t low = static_cast<size_t>(std::floor(position));
  const size_t high = std::min(low + 1, values.size() - 1);
  return values[low] + (position - static_cast<double>(low)) * (values[high] - values[low]);
}

double Mean(const std::vector<double>& values) {
  if (values.empty()) return 0.0;
  double sum = 0.0;
  for (double v : values) sum += v;
  return sum / static_cast<double>(values.size());
}

double ShareWithin(const std::vector<double>& values, double threshold) {
  if (values.empty()) return 0.0;
  size_t within = 0;
  for (double v : values) within += v <= threshold ? 1 : 0;
  return static_cast<double>(within) / static_cast<double>(values.size());
}

std::vector<double> Pool(const std::vector<const FrameEvalSamples*>& frames,
                         std::vector<double> FrameEvalSamples::*member) {
  std::vector<double> pooled;
  for (const FrameEvalSamples* frame : frames) {
    pooled.insert(pooled.end(), (frame->*member).begin(), (frame->*member).end());
  }
  return pooled;
}

// The samples of every frame at most its band's top high.
std::vector<double> PoolBelowTop(const std::vector<const FrameEvalSamples*>& frames,
                                 std::vector<double> FrameEvalSamples::*member,
                                 std::vector<float> FrameEvalSamples::*heights) {
  std::vector<double> pooled;
  for (const FrameEvalSamples* frame : frames) {
    const std::vector<double>& values = frame->*member;
    const std::vector<float>& z = frame->*heights;
    for (size_t i = 0; i < values.size(); ++i) {
      if (z[i] <= frame->max_height_m) pooled.push_back(values[i]);
    }
  }
  return pooled;
}

// The samples of every frame split by height (the bands of the first frame's options).
std::vector<HeightBandStats> HeightBands(const std::vector<const FrameEvalSamples*>& frames) {
  std::vector<HeightBandStats> bands;
  if (frames.empty() || frames.front()->height_bands_m.size() < 2) return bands;
  const std::vector<double>& edges = frames.front()->height_bands_m;
  const double threshold = frames.front()->completeness_threshold_m;
  for (size_t b = 0; b + 1 < edges.size(); ++b) {
    std::vector<double> accuracy, coverage;
    for (const FrameEvalSamples* frame : frames) {
      for (size_t i = 0; i < frame->scan_z.size(); ++i) {
        if (frame->scan_z[i] >= edges[b] && frame->scan_z[i] < edges[b + 1]) {
          accuracy.push_back(frame->scan_to_truth[i]);
        }
      }
      for (size_t i = 0; i < frame->truth_z.size(); ++i) {
        if (frame->truth_z[i] >= edges[b] && frame->truth_z[i] < edges[b + 1]) {
          coverage.push_back(frame->truth_to_scan[i]);
        }
      }
    }
    HeightBandStats band;
    band.z_min_mm = 1e3 * edges[b];
    band.z_max_mm = 1e3 * edges[b + 1];
    band.num_scan_samples = accuracy.size();
    band.num_truth_samples = coverage.size();
    band.accuracy_median_mm = 1e3 * Percentile(accuracy, 0.5);
    band.accuracy_p95_mm = 1e3 * Percentile(accuracy, 0.95);
    band.completeness = ShareWithin(coverage, threshold);
    bands.push_back(band);
  }
  return bands;
}

// Contact heights of every frame split by distance from the rim (the first frame's bands).
std::vector<RimBandStats> RimBands(const std::vector<const FrameEvalSamples*>& frames) {
  std::vector<RimBandStats> bands;
  if (frames.empty() || frames.front()->rim_bands_m.size() < 2) return bands;
  const std::vector<double>& edges = frames.front()->rim_bands_m;
  for (size_t b = 0; b + 1 < edges.size(); ++b) {
    std::vector<double> signed_z, abs_z;
    for (const FrameEvalSamples* frame : frames) {
      for (size_t i = 0; i < frame->contact_rim_distance.size(); ++i) {
        const double r = frame->contact_rim_distance[i];
        if (r >= edges[b] && r < edges[b + 1]) {
          signed_z.push_back(frame->contact_height[i]);
          abs_z.push_back(std::abs(frame->contact_height[i]));
        }
      }
    }
    RimBandStats band;
    band.rim_min_mm = 1e3 * edges[b];
    band.rim_max_mm = 1e3 * edges[b + 1];
    band.num_vertices = abs_z.size();
    band.height_median_mm = 1e3 * Percentile(abs_z, 0.5);
    band.height_p95_mm = 1e3 * Percentile(abs_z, 0.95);
    band.height_mean_mm = 1e3 * Mean(signed_z);
    bands.push_back(band);
  }
  return bands;
}

}  // namespace

void ReconEvalOptions::Check() const {
  OptionChecker check("ReconEvalOptions");
  check.Greater("sample_spacing_m", sample_spacing_m, 0.0);
  check.Greater("completeness_threshold_m", completeness_threshold_m, 0.0);
  check.Greater("sole_max_height_m", sole_max_height_m, 0.0);
  check.InRange("sole_max_normal_z", sole_max_normal_z, -1.0, 0.0);
  if (!std::isnan(max_height_m)) check.Greater("max_height_m", max_height_m, 0.0);
  check.GreaterEqual("cap_margin_m", cap_margin_m, 0.0);
  check.That("height_bands_m", height_bands_m.size(),
             height_bands_m.size() != 1 &&
                 std::is_sorted(height_bands_m.begin(), height_bands_m.end(),
                                std::less_equal<double>()),
             "must be empty or at least 2 strictly increasing heights");
  check.That("rim_bands_m", rim_bands_m.size(),
             rim_bands_m.size() != 1 &&
                 std::is_sorted(rim_bands_m.begin(), rim_bands_m.end(),
                                std::less_equal<double>()),
             "must be empty or at least 2 strictly increasing distances");
}

double FootTopHeight(const TruthFrameset& truth) {
  double top = std::numeric_limits<double>::infinity();
  for (int v : SingleBoundaryLoop(truth.fine_faces)) top = std::min(top, truth.fine_vertices(v, 2));
  return top;
}

double EvalMaxHeight(const TruthFrameset& truth, const ReconEvalOptions& options,
                     double scan_cap_height_m) {
  if (!std::isnan(options.max_height_m)) return options.max_height_m;
  double top = FootTopHeight(truth);
  if (!std::isnan(scan_cap_height_m)) top = std::min(top, scan_cap_height_m - options.cap_margin_m);
  return top;
}

FrameEvalSamples EvaluateScan(const TriMesh& scan, const TruthFrameset& truth,
                              const ReconEvalOptions& options, double scan_cap_height_m) {
  options.Check();
  if (truth.fine_vertices.rows() == 0 || truth.fine_faces.rows() == 0) {
    throw InvalidArgument(fmt::format("EvaluateScan: the truth of frameset {} has no mesh",
                                      truth.frameset));
  }
  if (scan.n_faces() == 0) {
    throw InvalidArgument(fmt::format("EvaluateScan: the scan of frameset {} has no faces",
                                      truth.frameset));
  }
  VertexMatrix truth_vertices;
  FaceMatrix truth_faces;
  TrueSurface(truth, truth_vertices, truth_faces);
  const MeshDistanceQuery truth_surface(truth_vertices, truth_faces);
  const MeshDistanceQuery scan_surface(scan);
  FrameEvalSamples result;
  result.completeness_threshold_m = options.completeness_threshold_m;
  result.height_bands_m = options.height_bands_m;
  result.max_height_m = EvalMaxHeight(truth, options, scan_cap_height_m);
  // The true surface is sampled up to the band's top or the last height band, whichever is
  // higher (the shank reaches far above both).
  double sampled_top = result.max_height_m;
  if (!options.height_bands_m.empty()) sampled_top = std::max(sampled_top, options.height_bands_m.back());
  const CutMesh sampled_truth = CutMeshAbove(truth_vertices, truth_faces, sampled_top);

  const SurfaceSamples scan_samples =
      SampleSurface(MeshVertices(scan), MeshFaces(scan), options.sample_spacing_m, options.seed);
  result.scan_to_truth = Distances(scan_samples.points, ClosestPoints(truth_surface, scan_samples.points));

  const SurfaceSamples truth_samples = SampleSurface(sampled_truth.vertices, sampled_truth.faces,
                                                     options.sample_spacing_m, options.seed + 1);
  result.truth_to_scan = Distances(truth_samples.points, ClosestPoints(scan_surface, truth_samples.points));
  for (const Eigen::Vector3d& p : scan_samples.points) result.scan_z.push_back(static_cast<float>(p.z()));
  for (const Eigen::Vector3d& p : truth_samples.points) result.truth_z.push_back(static_cast<float>(p.z()));
  for (size_t i = 0; i < truth_samples.points.size(); ++i) {
    if (truth_samples.points[i].z() < options.sole_max_height_m &&
        truth_samples.normals[i].z() <= options.sole_max_normal_z) {
      result.sole_truth_to_scan.push_back(result.truth_to_scan[i]);
    }
  }

  std::vector<Eigen::Vector3d> contact;
  for (size_t v = 0; v < truth.fine_contact.size(); ++v) {
    if (truth.fine_contact[v]) contact.push_back(truth.fine_vertices.row(static_cast<Eigen::Index>(v)));
  }
  result.contact_height = ScanHeights(scan_surface, contact);
  result.contact_rim_distance = RimDistances(truth);
  result.rim_bands_m = options.rim_bands_m;
  return result;
}

ReconEvalStats ReconEvalStats::From(const std::vector<const FrameEvalSamples*>& frames) {
  const std::vector<double> accuracy =
      PoolBelowTop(frames, &FrameEvalSamples::scan_to_truth, &FrameEvalSamples::scan_z);
  const std::vector<double> coverage =
      PoolBelowTop(frames, &FrameEvalSamples::truth_to_scan, &FrameEvalSamples::truth_z);
  const std::vector<double> sole = Pool(frames, &FrameEvalSamples::sole_truth_to_scan);
  const std::vector<double> height = Pool(frames, &FrameEvalSamples::contact_height);
  std::vector<double> abs_height(height.size());
  for (size_t i = 0; i < height.size(); ++i) abs_height[i] = std::abs(height[i]);
  const double threshold = frames.empty() ? 0.0 : frames.front()->completeness_threshold_m;
  ReconEvalStats stats;
  stats.num_scan_samples = accuracy.size();
  stats.num_truth_samples = coverage.size();
  stats.num_sole_samples = sole.size();
  stats.num_contact_vertices = height.size();
  stats.accuracy_median_mm = 1e3 * Percentile(accuracy, 0.5);
  stats.accuracy_p95_mm = 1e3 * Percentile(accuracy, 0.95);
  stats.accuracy_mean_mm = 1e3 * Mean(accuracy);
  stats.completeness = ShareWithin(coverage, threshold);
  stats.completeness_sole = ShareWithin(sole, threshold);
  stats.sole_distance_median_mm = 1e3 * Percentile(sole, 0.5);
  stats.contact_height_median_mm = 1e3 * Percentile(abs_height, 0.5);
  stats.contact_height_p95_mm = 1e3 * Percentile(abs_height, 0.95);
  stats.contact_height_max_mm = 1e3 * Percentile(abs_height, 1.0);
  stats.contact_height_mean_mm = 1e3 * Mean(height);
  stats.height_bands = HeightBands(frames);
  stats.rim_bands = RimBands(frames);
  return stats;
}

namespace {

nlohmann::json BandsJson(const std::vector<HeightBandStats>& bands) {
  nlohmann::json list = nlohmann::json::array();
  for (const HeightBandStats& b : bands) {
    list.push_back({{"z_min_mm", b.z_min_mm},
                    {"z_max_mm", b.z_max_mm},
                    {"num_scan_samples", b.num_scan_samples},
                    {"num_truth_samples", b.num_truth_samples},
                    {"accuracy_median_mm", b.accuracy_median_mm},
                    {"accuracy_p95_mm", b.accuracy_p95_mm},
                    {"completeness", b.completeness}});
  }
  return list;
}

nlohmann::json RimBandsJson(const std::vector<RimBandStats>& bands) {
  nlohmann::json list = nlohmann::json::array();
  for (const RimBandStats& b : bands) {
    list.push_back({{"rim_min_mm", b.rim_min_mm},
                    {"rim_max_mm", b.rim_max_mm},
                    {"num_vertices", b.num_vertices},
                    {"height_median_mm", b.height_median_mm},
                    {"height_p95_mm", b.height_p95_mm},
                    {"height_mean_mm", b.height_mean_mm}});
  }
  return list;
}

}  // namespace

nlohmann::json ReconEvalStats::ToJson() const {
  return {{"num_scan_samples", num_scan_samples},
          {"num_truth_samples", num_truth_samples},
          {"num_sole_samples", num_sole_samples},
          {"num_contact_vertices", num_contact_vertices},
          {"accuracy_median_mm", accuracy_median_mm},
          {"accuracy_p95_mm", accuracy_p95_mm},
          {"accuracy_mean_mm", accuracy_mean_mm},
          {"completeness", completeness},
          {"completeness_sole", completeness_sole},
          {"sole_distance_median_mm", sole_distance_median_mm},
          {"contact_height_median_mm", contact_height_median_mm},
          {"contact_height_p95_mm", contact_height_p95_mm},
          {"contact_height_max_mm", contact_height_max_mm},
          {"contact_height_mean_mm", contact_height_mean_mm},
          {"height_bands", BandsJson(height_bands)},
          {"contact_rim_bands", RimBandsJson(rim_bands)}};
}

nlohmann::json ReconEval::ToJson() const {
  nlohmann::json frame_list = nlohmann::json::array();
  for (const FrameEval& frame : frames) {
    nlohmann::json entry = frame.stats.ToJson();
    entry["frameset"] = frame.frameset;
    entry["max_height_m"] = frame.max_height_m;
    entry["scan_cap_height_m"] = std::isnan(frame.scan_cap_height_m)
                                     ? nlohmann::json()
                                     : nlohmann::json(frame.scan_cap_height_m);
    frame_list.push_back(entry);
  }
  return {{"overall", overall.ToJson()},
          {"frames", frame_list},
          {"num_failed_frames", num_failed_frames},
          {"frames_without_truth", frames_without_truth}};
}

std::string ReconEval::Report() const {
  std::string text = fmt::format("{:>8}  {:>9}  {:>10} {:>10}  {:>9} {:>9}  {:>10} {:>10}\n",
                                 "frame", "below z", "acc med", "acc p95", "complete", "sole",
                                 "contact", "contact");
  text += fmt::format("{:>8}  {:>9}  {:>10} {:>10}  {:>9} {:>9}  {:>10} {:>10}\n", "", "mm", "mm",
                      "mm", "%", "%", "p95 mm", "mean mm");
  const auto row = [](const std::string& name, const std::string& top, const ReconEvalStats& s) {
    return fmt::format("{:>8}  {:>9}  {:>10.3f} {:>10.3f}  {:>9.2f} {:>9.2f}  {:>10.3f} {:>10.3f}\n",
                       name, top, s.accuracy_median_mm, s.accuracy_p95_mm, 100.0 * s.completeness,
                       100.0 * s.completeness_sole, s.contact_height_p95_mm,
                       s.contact_height_mean_mm);
  };
  for (const FrameEval& frame : frames) {
    text += row(fmt::format("{:06d}", frame.frameset), fmt::format("{:.1f}", 1e3 * frame.max_height_m),
                frame.stats);
  }
  text += row("all", "", overall);
  if (!overall.height_bands.empty()) {
    text += fmt::format("\nAll samples by height (the shank and the scan above the measured band "
                        "included):\n{:>17}  {:>9} {:>10} {:>10}  {:>9} {:>9}\n", "height mm", "scan",
                        "acc med", "acc p95", "truth", "complete");
    for (const HeightBandStats& b : overall.height_bands) {
      text += fmt::format("{:>7.0f} - {:>7.0f}  {:>9} {:>10.3f} {:>10.3f}  {:>9} {:>9.2f}\n",
                          b.z_min_mm, b.z_max_mm, b.num_scan_samples, b.accuracy_median_mm,
                          b.accuracy_p95_mm, b.num_truth_samples, 100.0 * b.completeness);
    }
  }
  if (!overall.rim_bands.empty() && overall.num_contact_vertices > 0) {
    text += fmt::format("\nContact height by distance from the contact rim (x-y, to the nearest "
                        "true vertex lifting off):\n{:>17}  {:>9} {:>10} {:>10} {:>10}\n",
                        "rim mm", "vertices", "|z| med", "|z| p95", "mean z");
    for (const RimBandStats& b : overall.rim_bands) {
      text += fmt::format("{:>7.0f} - {:>7.0f}  {:>9} {:>10.3f} {:>10.3f} {:>10.3f}\n", b.rim_min_mm,
                          b.rim_max_mm, b.num_vertices, b.height_median_mm, b.height_p95_mm,
                          b.height_mean_mm);
    }
  }
  if (num_failed_frames > 0) text += fmt::format("{} frames failed to reconstruct\n", num_failed_frames);
  if (!frames_without_truth.empty()) {
    text += fmt::format("{} frames have no truth\n", frames_without_truth.size());
  }
  return text;
}

ReconEval EvaluateReconOutput(const std::filesystem::path& recon_dir,
                              const std::filesystem::path& truth_dir,
                              const ReconEvalOptions& options) {
  options.Check();
  const std::vector<ReconFrameRecord> records = ReadReconFrameRecords(recon_dir);
  if (records.empty()) {
    throw NotFound(fmt::format("{}: no frame summaries in {}/frames; run footscan reconstruct first",
                               recon_dir.string(), recon_dir.string()));
  }
  const GroundTruth truth = ReadGroundTruth(truth_dir);
  std::map<frameset_id_t, const TruthFrameset*> truth_by_id;
  for (const TruthFrameset& frameset : truth.framesets) truth_by_id[frameset.frameset] = &frameset;

  ReconEval eval;
  std::vector<FrameEvalSamples> samples;
  for (const ReconFrameRecord& record : records) {
    if (record.status != ReconFrameStatus::kOk) {
      ++eval.num_failed_frames;
      continue;
    }
    const auto found = truth_by_id.find(record.frameset);
    if (found == truth_by_id.end()) {
      eval.frames_without_truth.push_back(record.frameset);
      continue;
    }
    const TriMesh scan = ReadMesh(recon_dir / "frames" / record.mesh_file);
    const double cap = record.summary.cap_height_m;
    samples.push_back(EvaluateScan(scan, *found->second, options, cap));
    eval.frames.push_back({record.frameset, samples.back().max_height_m, cap, {}});
  }
  std::vector<const FrameEvalSamples*> all;
  for (size_t i = 0; i < samples.size(); ++i) {
    eval.frames[i].stats = ReconEvalStats::From({&samples[i]});
    all.push_back(&samples[i]);
  }
  eval.overall = ReconEvalStats::From(all);
  return eval;
}

}  // namespace footscan
