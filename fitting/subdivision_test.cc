// Loop subdivision as a sparse linear map: it reproduces OpenMesh's subdivider exactly, its
// rows are affine (sum to 1), the sizes follow V + E per level, and the smooth foot stays
// close to the coarse one.
#include "fitting/subdivision.h"

#include "core/error.h"
#include "fitting/foot_template.h"

#include <OpenMesh/Tools/Subdivider/Uniform/LoopT.hh>
#include <gtest/gtest.h>

namespace footscan {
namespace {

// The two-level map of the default template, built once for the tests that only read it.
const SubdivisionMap& TwoLevelMap() {
  static const SubdivisionMap map =
      BuildLoopSubdivision(BuildFootTemplate().faces, kFootNumVertices, 2);
  return map;
}

TEST(Subdivision, MapEqualsOpenMeshLoopOnTheFoot) {
  const FootTemplate foot = BuildFootTemplate();
  for (int levels : {1, 2}) {
    const SubdivisionMap map =
        levels == 2 ? TwoLevelMap() : BuildLoopSubdivision(foot.faces, kFootNumVertices, levels);
    TriMesh reference = MeshFromArrays(foot.vertices, foot.faces);
    OpenMesh::Subdivider::Uniform::LoopT<TriMesh, double> loop;
    ASSERT_TRUE(loop(reference, levels));
    const VertexMatrix expected = MeshVertices(reference);
    const VertexMatrix actual = map.Apply(foot.vertices);
    ASSERT_EQ(actual.rows(), expected.rows());
    EXPECT_LT((actual - expected).cwiseAbs().maxCoeff(), 1e-12);
    EXPECT_EQ(map.fine_faces, MeshFaces(reference));
    EXPECT_EQ(map.fine_faces.rows(), kFootNumFaces * (levels == 1 ? 4 : 16));
  }
}

TEST(Subdivision, SizesRowsAndOpeningAreAsExpected) {
  const FootTemplate foot = BuildFootTemplate();
  const SubdivisionMap& map = TwoLevelMap();
  // V' = V + E per level: E = (3F + boundary) / 2 = (3 * 515 + 15) / 2 = 780 -> 1046, then
  // E = (3 * 2060 + 30) / 2 = 3105 -> 4151.
  EXPECT_EQ(map.num_fine_vertices(), 4151);
  for (int r = 0; r < map.fine_from_coarse.rows(); ++r) {
    EXPECT_NEAR(map.fine_from_coarse.row(r).sum(), 1.0, 1e-12) << r;
  }
  // Sparse: each fine vertex depends on a few coarse ones.
  EXPECT_LT(map.fine_from_coarse.nonZeros(), 30L * map.num_fine_vertices());
  const TriMesh fine = map.FineMesh(foot.vertices);
  EXPECT_EQ(ComputeMeshStats(fine).boundary_edges, 4u * kFootLegCutEdges);
}

TEST(Subdivision, SmoothFootStaysCloseToTheCoarseOne) {
  const FootTemplate foot = BuildFootTemplate();
  const SubdivisionMap& map = TwoLevelMap();
  const VertexMatrix fine = map.Apply(foot.vertices);
  const Eigen::Vector3d coarse_extent =
      foot.vertices.colwise().maxCoeff() - foot.vertices.colwise().minCoeff();
  const Eigen::Vector3d fine_extent = fine.colwise().maxCoeff() - fine.colwise().minCoeff();
  // Loop subdivision (approximating) shrinks convex parts: within 12 mm on a 260 mm foot.
  EXPECT_LT((coarse_extent - fine_extent).cwiseAbs().maxCoeff(), 0.012);
  EXPECT_GT(fine_extent.z(), 0.25);
  // A translated coarse mesh gives the translated fine mesh (rows are affine weights).
  VertexMatrix moved = foot.vertices;
  moved.rowwise() += Eigen::RowVector3d(0.1, -0.2, 0.3);
  VertexMatrix expected = fine;
  expected.rowwise() += Eigen::RowVector3d(0.1, -0.2, 0.3);
  EXPECT_LT((map.Apply(moved) - expected).cwiseAbs().maxCoeff(), 1e-12);
}

TEST(Subdivision, RejectsBadInput) {
  const FootTemplate foot = BuildFootTemplate();
  EXPECT_THROW(BuildLoopSubdivision(foot.faces, kFootNumVertices, 5), InvalidArgument);
  EXPECT_THROW(BuildLoopSubdivision(foot.faces, 10, 1), InvalidArgument);  // index out of range
  const SubdivisionMap map = BuildLoopSubdivision(foot.faces, kFootNumVertices, 1);
  EXPECT_THROW(map.Apply(VertexMatrix::Zero(10, 3)), InvalidArgument);
}

}  // namespace
}  // namespace footscan
