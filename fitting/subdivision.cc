#include "fitting/subdivision.h"

#include "core/error.h"
#include "core/parallel.h"

#include <OpenMesh/Tools/Subdivider/Uniform/LoopT.hh>
#include <fmt/format.h>

#include <vector>

namespace footscan {
namespace {

// Entries below this are dropped from the map (the subdivision weights are products of
// fractions such as 1/8 and 3/8 and valence weights, far above it).
constexpr double kDropBelow = 1e-14;

// The coarse mesh with the unit vectors of coarse vertices first..first+2 as points,
// subdivided: its points are three columns of the map.
TriMesh SubdivideBasis(const TriMesh& coarse, int first, int levels) {
  TriMesh mesh = coarse;
  for (const auto vh : mesh.vertices()) {
    TriMesh::Point point(0, 0, 0);
    if (vh.idx() >= first && vh.idx() < first + 3) point[vh.idx() - first] = 1.0;
    mesh.set_point(vh, point);
  }
  if (levels > 0) {
    OpenMesh::Subdivider::Uniform::LoopT<TriMesh, double> loop;
    if (!loop(mesh, static_cast<size_t>(levels))) {
      throw InvalidArgument("Loop subdivision failed (the mesh must be a manifold triangle mesh)");
    }
  }
  return mesh;
}

}  // namespace

SubdivisionMap BuildLoopSubdivision(const FaceMatrix& faces, int num_vertices, int levels) {
  if (levels < 0 || levels > 4) {
    throw InvalidArgument(fmt::format("subdivision levels = {}: must be in [0, 4]", levels));
  }
  if (num_vertices <= 0) {
    throw InvalidArgument(fmt::format("subdivision of {} vertices: must be > 0", num_vertices));
  }
  SubdivisionMap map;
  map.levels = levels;
  map.num_coarse_vertices = num_vertices;
  // One subdivision run per batch of three coarse vertices, in parallel; the batches' entries
  // are concatenated in order, so the result does not depend on the scheduling.
  const TriMesh coarse = MeshFromArrays(VertexMatrix::Zero(num_vertices, 3), faces);
  const size_t num_batches = (num_vertices + 2) / 3;
  std::vector<std::vector<Eigen::Triplet<double>>> batch_entries(num_batches);
  std::vector<int> batch_fine(num_batches, 0);
  ParallelFor(0, num_batches, [&](size_t batch) {
    const int first = static_cast<int>(3 * batch);
    const TriMesh fine = SubdivideBasis(coarse, first, levels);
    batch_fine[batch] = static_cast<int>(fine.n_vertices());
    if (batch == 0) map.fine_faces = MeshFaces(fine);
    for (const auto vh : fine.vertices()) {
      const auto& p = fine.point(vh);
      for (int k = 0; k < 3 && first + k < num_vertices; ++k) {
        if (std::abs(p[k]) > kDropBelow)
          batch_entries[batch].emplace_back(vh.idx(), first + k, p[k]);
      }
    }
  });
  std::vector<Eigen::Triplet<double>> entries;
  for (const auto& batch : batch_entries) entries.insert(entries.end(), batch.begin(), batch.end());
  const int num_fine = batch_fine[0];
  map.fine_from_coarse.resize(num_fine, num_vertices);
  map.fine_from_coarse.setFromTriplets(entries.begin(), entries.end());
  return map;
}

VertexMatrix SubdivisionMap::Apply(const VertexMatrix& coarse) const {
  if (coarse.rows() != num_coarse_vertices) {
    throw InvalidArgument(fmt::format("subdivision map of {} coarse vertices applied to {}",
                                      num_coarse_vertices, coarse.rows()));
  }
  return fine_from_coarse * coarse;
}

TriMesh SubdivisionMap::FineMesh(const VertexMatrix& coarse) const {
  return MeshFromArrays(Apply(coarse), fine_faces);
}

}  // namespace footscan
