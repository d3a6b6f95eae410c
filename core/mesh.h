// The project's triangle mesh: an OpenMesh TriMesh with double-precision points and normals,
// vertex and face normals and vertex colours, in metres. Helpers convert to and from plain
// Eigen arrays (V x 3 vertices, F x 3 triangles), the form the model and renderer use.
#pragma once

#include <OpenMesh/Core/Mesh/TriMesh_ArrayKernelT.hh>

#include <Eigen/Core>

#include <filesystem>

namespace footscan {

struct MeshTraits : public OpenMesh::DefaultTraits {
  using Point = OpenMesh::Vec3d;
  using Normal = OpenMesh::Vec3d;
  using Color = OpenMesh::Vec3uc;
  VertexAttributes(OpenMesh::Attributes::Normal | OpenMesh::Attributes::Color |
                   OpenMesh::Attributes::Status);
  FaceAttributes(OpenMesh::Attributes::Normal | OpenMesh::Attributes::Status);
  EdgeAttributes(OpenMesh::Attributes::Status);
  HalfedgeAttributes(OpenMesh::Attributes::PrevHalfedge);
};

using TriMesh = OpenMesh::TriMesh_ArrayKernelT<MeshTraits>;

using VertexMatrix = Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>;
using FaceMatrix = Eigen::Matrix<int, Eigen::Dynamic, 3, Eigen::RowMajor>;

// Builds a mesh from vertices and triangles and computes normals. Throws InvalidArgument for
// an index out of range or a non-manifold triangle OpenMesh cannot add (naming the face).
TriMesh MeshFromArrays(const VertexMatrix& vertices, const FaceMatrix& faces);
VertexMatrix MeshVertices(const TriMesh& mesh);
FaceMatrix MeshFaces(const TriMesh& mesh);

// Axis-aligned bounds, surface area (m^2) and enclosed volume (m^3, for closed meshes).
struct MeshStats {
  size_t num_vertices = 0;
  size_t num_faces = 0;
  Eigen::Vector3d min = Eigen::Vector3d::Zero();
  Eigen::Vector3d max = Eigen::Vector3d::Zero();
  double area_m2 = 0;
  double volume_m3 = 0;
  size_t boundary_edges = 0;  // 0 for a watertight mesh
};
MeshStats ComputeMeshStats(const TriMesh& mesh);

}  // namespace footscan
