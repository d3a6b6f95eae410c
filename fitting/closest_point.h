// Nearest-neighbour queries for the fitting's correspondences: a KD-tree over a point set
// (nanoflann, Blanco & Rai 2014) and closest points on a triangle mesh (Ericson, Real-Time
// Collision Detection, 5.1.5), found among the faces around the mesh's k nearest vertices,
// which is exact for meshes whose triangles are small against the query's distance to them
// and a close approximation otherwise (the ICP loop re-computes correspondences anyway).
#pragma once

#include <Eigen/Core>

#include <cstdint>
#include <memory>
#include <vector>

#include "core/mesh.h"

namespace footscan {

// A KD-tree over the rows of a V x 3 point matrix (copied; the tree owns its points).
class PointKdTree {
 public:
  explicit PointKdTree(const VertexMatrix& points);
  ~PointKdTree();
  PointKdTree(const PointKdTree&) = delete;
  PointKdTree& operator=(const PointKdTree&) = delete;

  int size() const { return static_cast<int>(points_.rows()); }
  const VertexMatrix& points() const { return points_; }
  // Index of the nearest point and its squared distance; -1 for an empty tree.
  int Nearest(const Eigen::Vector3d& query, double* squared_distance = nullptr) const;
  // Indices of the k nearest points, nearest first (fewer when the tree is smaller).
  std::vector<int> KNearest(const Eigen::Vector3d& query, int k) const;
  // The same into caller-owned arrays of k entries (no allocation); returns the count found.
  int KNearest(const Eigen::Vector3d& query, int k, uint32_t* indices, double* squared) const;

 private:
  struct Index;
  VertexMatrix points_;
  std::unique_ptr<Index> index_;
};

// Closest point of triangle (a, b, c) to p; barycentric weights (of a, b, c) in `weights`.
Eigen::Vector3d ClosestPointOnTriangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                                       const Eigen::Vector3d& b, const Eigen::Vector3d& c,
                                       Eigen::Vector3d* weights);

struct SurfacePoint {
  int face = -1;                                       // -1: none found
  Eigen::Vector3d weights = Eigen::Vector3d::Zero();   // barycentric weights of the face's corners
  Eigen::Vector3d point = Eigen::Vector3d::Zero();
  double distance = 0.0;
};

// Closest points on a triangle mesh (vertices and faces copied).
class MeshClosestPoint {
 public:
  static constexpr int kMaxCandidates = 32;
  // `candidate_vertices`: nearest mesh vertices whose incident faces are searched, [1, 32].
  MeshClosestPoint(const VertexMatrix& vertices, const FaceMatrix& faces,
                   int candidate_vertices = 4);
  SurfacePoint Query(const Eigen::Vector3d& p) const;
  const VertexMatrix& vertices() const { return tree_.points(); }
  const FaceMatrix& faces() const { return faces_; }

 private:
  PointKdTree tree_;
  FaceMatrix faces_;
  std::vector<int> vertex_face_start_, vertex_faces_;  // CSR: the faces around each vertex
  int candidate_vertices_;
};

// Area-weighted vertex normals of a triangle mesh (unit; zero for isolated vertices).
VertexMatrix VertexNormals(const VertexMatrix& vertices, const FaceMatrix& faces);

}  // namespace footscan
