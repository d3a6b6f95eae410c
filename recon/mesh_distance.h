// Distances between a mesh and points or another mesh, for tests and `footscan eval recon`:
// exact closest points on the triangles through an Embree 3 BVH (rtcPointQuery, closest point on
// a triangle after Ericson, "Real-Time Collision Detection", 2005, 5.1.5), ray casts, area-uniform
// surface samples and the accuracy / completeness figures of issue 8:
//   accuracy      distance from the scan's surface to the true surface (median, 95th percentile)
//   completeness  share of the true surface within a threshold (1 mm) of the scan.
#pragma once

#include <Eigen/Core>

#include <cstdint>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "core/mesh.h"

namespace footscan {

struct ClosestPoint {
  Eigen::Vector3d point = Eigen::Vector3d::Zero();
  double distance = 0.0;  // metres
  int face = -1;          // triangle index, -1 if none within the search radius
};

struct MeshRayHit {
  double distance = 0.0;  // along the unit direction, metres
  int face = -1;
  Eigen::Vector3d point = Eigen::Vector3d::Zero();
  Eigen::Vector3d normal = Eigen::Vector3d::Zero();  // unit geometric normal of the face
};

// An immutable, thread-safe query structure over one triangle mesh.
class MeshDistanceQuery {
 public:
  MeshDistanceQuery(const VertexMatrix& vertices, const FaceMatrix& faces);
  explicit MeshDistanceQuery(const TriMesh& mesh);
  ~MeshDistanceQuery();
  MeshDistanceQuery(const MeshDistanceQuery&) = delete;
  MeshDistanceQuery& operator=(const MeshDistanceQuery&) = delete;

  // The closest point on the surface within max_distance_m (face = -1 when there is none).
  ClosestPoint Closest(const Eigen::Vector3d& point,
                       double max_distance_m = std::numeric_limits<double>::infinity()) const;
  // The first hit of the ray origin + t direction, t in [t_near, t_far].
  std::optional<MeshRayHit> Intersect(const Eigen::Vector3d& origin,
                                      const Eigen::Vector3d& direction, double t_near = 0.0,
                                      double t_far = std::numeric_limits<double>::infinity()) const;
  const VertexMatrix& vertices() const { return vertices_; }
  const FaceMatrix& faces() const { return faces_; }

 private:
  struct Embree;
  VertexMatrix vertices_;
  FaceMatrix faces_;
  std::unique_ptr<Embree> embree_;
};

struct DistanceStats {
  size_t count = 0;
  double median_m = 0.0;
  double p95_m = 0.0;
  double mean_m = 0.0;
  double max_m = 0.0;
  std::string BriefReport() const;  // "median 0.12 mm, p95 0.41 mm, max 1.9 mm (n = 20000)"
};
DistanceStats ComputeDistanceStats(std::vector<double> distances_m);

// `count` points spread uniformly by area over the mesh (seeded, deterministic).
std::vector<Eigen::Vector3d> SampleSurface(const VertexMatrix& vertices, const FaceMatrix& faces,
                                           size_t count, uint64_t seed = 1);
std::vector<Eigen::Vector3d> SampleSurface(const TriMesh& mesh, size_t count, uint64_t seed = 1);

// Unsigned distance of every point to the mesh (parallel).
std::vector<double> DistancesToMesh(const MeshDistanceQuery& mesh,
                                    const std::vector<Eigen::Vector3d>& points);

struct MeshComparisonOptions {
  size_t num_samples = 100000;              // surface samples on each mesh, > 0
  double completeness_threshold_m = 0.001;  // "within 1 mm", > 0
  uint64_t seed = 1;
  void Check() const;
};

struct MeshComparison {
  DistanceStats accuracy;        // scan samples -> truth surface
  DistanceStats truth_to_scan;   // truth samples -> scan surface
  double completeness = 0.0;     // share of truth samples within the threshold, [0, 1]
  std::string BriefReport() const;
};

MeshComparison CompareMeshes(const TriMesh& scan, const TriMesh& truth,
                             const MeshComparisonOptions& options = {});

}  // namespace footscan
