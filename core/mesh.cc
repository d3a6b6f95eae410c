#include "core/mesh.h"

#include <Eigen/Geometry>
#include <fmt/format.h>

#include <vector>

#include "core/error.h"

namespace footscan {

TriMesh MeshFromArrays(const VertexMatrix& vertices, const FaceMatrix& faces) {
  TriMesh mesh;
  std::vector<TriMesh::VertexHandle> handles;
  handles.reserve(vertices.rows());
  for (Eigen::Index i = 0; i < vertices.rows(); ++i) {
    handles.push_back(mesh.add_vertex(TriMesh::Point(vertices(i, 0), vertices(i, 1), vertices(i, 2))));
  }
  for (Eigen::Index f = 0; f < faces.rows(); ++f) {
    std::array<TriMesh::VertexHandle, 3> corners;
    for (int k = 0; k < 3; ++k) {
      const int index = faces(f, k);
      if (index < 0 || index >= vertices.rows()) {
        throw InvalidArgument(fmt::format("face {} corner {} = {}: must be in [0, {})", f, k, index,
                                          vertices.rows()));
      }
      corners[k] = handles[index];
    }
    if (!mesh.add_face(corners[0], corners[1], corners[2]).is_valid()) {
      throw InvalidArgument(fmt::format(
          "face {} ({}, {}, {}) is non-manifold or degenerate and cannot be added", f,
          faces(f, 0), faces(f, 1), faces(f, 2)));
    }
  }
  mesh.update_normals();
  return mesh;
}

VertexMatrix MeshVertices(const TriMesh& mesh) {
  VertexMatrix vertices(mesh.n_vertices(), 3);
  for (const auto vh : mesh.vertices()) {
    const auto& p = mesh.point(vh);
    vertices.row(vh.idx()) << p[0], p[1], p[2];
  }
  return vertices;
}

FaceMatrix MeshFaces(const TriMesh& mesh) {
  FaceMatrix faces(mesh.n_faces(), 3);
  for (const auto fh : mesh.faces()) {
    int k = 0;
    for (const auto vh : mesh.fv_range(fh)) faces(fh.idx(), k++) = vh.idx();
  }
  return faces;
}

MeshStats ComputeMeshStats(const TriMesh& mesh) {
  MeshStats stats;
  stats.num_vertices = mesh.n_vertices();
  stats.num_faces = mesh.n_faces();
  if (mesh.n_vertices() == 0) return stats;
  stats.min = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  stats.max = -stats.min;
  for (const auto vh : mesh.vertices()) {
    const auto& p = mesh.point(vh);
    const Eigen::Vector3d point(p[0], p[1], p[2]);
    stats.min = stats.min.cwiseMin(point);
    stats.max = stats.max.cwiseMax(point);
  }
  for (const auto fh : mesh.faces()) {
    std::array<Eigen::Vector3d, 3> c;
    int k = 0;
    for (const auto vh : mesh.fv_range(fh)) {
      const auto& p = mesh.point(vh);
      c[k++] = Eigen::Vector3d(p[0], p[1], p[2]);
    }
    stats.area_m2 += 0.5 * (c[1] - c[0]).cross(c[2] - c[0]).norm();
    stats.volume_m3 += c[0].dot(c[1].cross(c[2])) / 6.0;
  }
  for (const auto eh : mesh.edges()) stats.boundary_edges += mesh.is_boundary(eh) ? 1 : 0;
  return stats;
}

}  // namespace footscan
