#include "fitting/closest_point.h"

#include <Eigen/Geometry>
#include <nanoflann.hpp>

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/error.h"

namespace footscan {

namespace {

// nanoflann's dataset interface over the row-major point matrix.
struct PointCloudAdaptor {
  const VertexMatrix* points;
  size_t kdtree_get_point_count() const { return static_cast<size_t>(points->rows()); }
  double kdtree_get_pt(size_t index, size_t dim) const {
    return (*points)(static_cast<Eigen::Index>(index), static_cast<Eigen::Index>(dim));
  }
  template <class BBox>
  bool kdtree_get_bbox(BBox&) const {
    return false;
  }
};

using KdTree = nanoflann::KDTreeSingleIndexAdaptor<
    nanoflann::L2_Simple_Adaptor<double, PointCloudAdaptor>, PointCloudAdaptor, 3, uint32_t>;

}  // namespace

struct PointKdTree::Index {
  PointCloudAdaptor adaptor;
  KdTree tree;
  explicit Index(const VertexMatrix* points)
      : adaptor{points}, tree(3, adaptor, nanoflann::KDTreeSingleIndexAdaptorParams(12)) {
    tree.buildIndex();
  }
};

PointKdTree::PointKdTree(const VertexMatrix& points) : points_(points) {
  if (points_.rows() > 0) index_ = std::make_unique<Index>(&points_);
}

PointKdTree::~PointKdTree() = default;

int PointKdTree::Nearest(const Eigen::Vector3d& query, double* squared_distance) const {
  if (!index_) return -1;
  uint32_t index = 0;
  double distance = 0.0;
  index_->tree.knnSearch(query.data(), 1, &index, &distance);
  if (squared_distance != nullptr) *squared_distance = distance;
  return static_cast<int>(index);
}

int PointKdTree::KNearest(const Eigen::Vector3d& query, int k, uint32_t* indices,
                          double* squared) const {
  if (!index_ || k <= 0) return 0;
  return static_cast<int>(
      index_->tree.knnSearch(query.data(), static_cast<size_t>(k), indices, squared));
}

std::vector<int> PointKdTree::KNearest(const Eigen::Vector3d& query, int k) const {
  if (!index_ || k <= 0) return {};
  std::vector<uint32_t> indices(static_cast<size_t>(k));
  std::vector<double> distances(static_cast<size_t>(k));
  const size_t found = index_->tree.knnSearch(query.data(), static_cast<size_t>(k),
                                              indices.data(), distances.data());
  return std::vector<int>(indices.begin(), indices.begin() + static_cast<long>(found));
}

Eigen::Vector3d ClosestPointOnTriangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                                       const Eigen::Vector3d& b, const Eigen::Vector3d& c,
                                       Eigen::Vector3d* weights) {
  // Voronoi regions of the vertices, edges and face (Ericson 5.1.5).
  const Eigen::Vector3d ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0.0 && d2 <= 0.0) return *weights = {1, 0, 0}, a;
  const Eigen::Vector3d bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0.0 && d4 <= d3) return *weights = {0, 1, 0}, b;
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0) {
    const double v = d1 / (d1 - d3);
    *weights = {1 - v, v, 0};
    return a + v * ab;
  }
  const Eigen::Vector3d cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0.0 && d5 <= d6) return *weights = {0, 0, 1}, c;
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0) {
    const double w = d2 / (d2 - d6);
    *weights = {1 - w, 0, w};
    return a + w * ac;
  }
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0) {
    const double w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
    *weights = {0, 1 - w, w};
    return b + w * (c - b);
  }
  const double denom = va + vb + vc;
  if (!(std::abs(denom) > 0.0)) return *weights = {1, 0, 0}, a;  // degenerate triangle
  const double v = vb / denom, w = vc / denom;
  *weights = {1 - v - w, v, w};
  return a + ab * v + ac * w;
}

MeshClosestPoint::MeshClosestPoint(const VertexMatrix& vertices, const FaceMatrix& faces,
                                   int candidate_vertices)
    : tree_(vertices),
      faces_(faces),
      candidate_vertices_(std::clamp(candidate_vertices, 1, kMaxCandidates)) {
  const int nv = static_cast<int>(vertices.rows());
  vertex_face_start_.assign(static_cast<size_t>(nv) + 1, 0);
  for (int f = 0; f < faces_.rows(); ++f) {
    for (int k = 0; k < 3; ++k) {
      const int v = faces_(f, k);
      if (v < 0 || v >= nv) {
        throw InvalidArgument("MeshClosestPoint: face " + std::to_string(f) +
                              " has vertex index " + std::to_string(v) + " out of range");
      }
      ++vertex_face_start_[static_cast<size_t>(v) + 1];
    }
  }
  for (int v = 0; v < nv; ++v) vertex_face_start_[v + 1] += vertex_face_start_[v];
  vertex_faces_.resize(static_cast<size_t>(vertex_face_start_[nv]));
  std::vector<int> fill(vertex_face_start_.begin(), vertex_face_start_.end() - 1);
  for (int f = 0; f < faces_.rows(); ++f) {
    for (int k = 0; k < 3; ++k) vertex_faces_[fill[faces_(f, k)]++] = f;
  }
}

SurfacePoint MeshClosestPoint::Query(const Eigen::Vector3d& p) const {
  SurfacePoint best;
  best.distance = std::numeric_limits<double>::infinity();
  const VertexMatrix& v = tree_.points();
  uint32_t nearest[kMaxCandidates];
  double squared[kMaxCandidates];
  const int found = tree_.KNearest(p, candidate_vertices_, nearest, squared);
  for (int n = 0; n < found; ++n) {
    const int vertex = static_cast<int>(nearest[n]);
    for (int k = vertex_face_start_[vertex]; k < vertex_face_start_[vertex + 1]; ++k) {
      const int f = vertex_faces_[k];
      Eigen::Vector3d weights;
      const Eigen::Vector3d q = ClosestPointOnTriangle(
          p, v.row(faces_(f, 0)).transpose(), v.row(faces_(f, 1)).transpose(),
          v.row(faces_(f, 2)).transpose(), &weights);
      const double d2 = (q - p).squaredNorm();
      if (d2 < best.distance) best = SurfacePoint{f, weights, q, d2};
    }
  }
  if (best.face >= 0) best.distance = std::sqrt(best.distance);
  return best;
}

VertexMatrix VertexNormals(const VertexMatrix& vertices, const FaceMatrix& faces) {
  VertexMatrix normals = VertexMatrix::Zero(vertices.rows(), 3);
  for (int f = 0; f < faces.rows(); ++f) {
    const Eigen::Vector3d a = vertices.row(faces(f, 0)), b = vertices.row(faces(f, 1)),
                          c = vertices.row(faces(f, 2));
    const Eigen::Vector3d n = (b - a).cross(c - a);  // twice the area times the unit normal
    for (int k = 0; k < 3; ++k) normals.row(faces(f, k)) += n.transpose();
  }
  for (int v = 0; v < normals.rows(); ++v) {
    const double norm = normals.row(v).norm();
    if (norm > 0.0) normals.row(v) /= norm;
  }
  return normals;
}

}  // namespace footscan
