// The fusion stage on depth of known surfaces: a sphere pressed onto the glass (flat contact disc)
// seen by the six pods of the lab rig, with noise on depth and normals.
#include "recon/fusion_stage.h"

#include <gtest/gtest.h>

#include <cmath>

#include "calib/example_rigs.h"
#include "core/error.h"
#include "recon/fusion_stage_synthetic.h"
#include "recon/mesh_distance.h"

namespace footscan {
namespace {

constexpr double kRadius = 0.04;
constexpr double kCentreZ = 0.03;  // the sphere is cut by the glass: a contact disc of 26.5 mm

// A UV sphere with every vertex below the glass moved onto it: the truth of a pressed ball.
TriMesh PressedSphere(int rings = 160, int segments = 320) {
  VertexMatrix v((rings - 1) * segments + 2, 3);
  v.row(0) = Eigen::RowVector3d(0, 0, kCentreZ + kRadius);
  v.row(1) = Eigen::RowVector3d(0, 0, std::max(kCentreZ - kRadius, 0.0));
  for (int r = 1; r < rings; ++r) {
    const double theta = M_PI * r / rings;
    for (int s = 0; s < segments; ++s) {
      const double phi = 2 * M_PI * s / segments;
      const Eigen::RowVector3d p(kRadius * std::sin(theta) * std::cos(phi),
                                 kRadius * std::sin(theta) * std::sin(phi),
                                 kCentreZ + kRadius * std::cos(theta));
      v.row(2 + (r - 1) * segments + s) = p;
      v(2 + (r - 1) * segments + s, 2) = std::max(p.z(), 0.0);
    }
  }
  auto ring = [&](int r, int s) { return 2 + (r - 1) * segments + (s % segments); };
  FaceMatrix f(2 * segments * (rings - 1), 3);
  int n = 0;
  for (int s = 0; s < segments; ++s) {
    f.row(n++) = Eigen::RowVector3i(0, ring(1, s), ring(1, s + 1));
    f.row(n++) = Eigen::RowVector3i(1, ring(rings - 1, s + 1), ring(rings - 1, s));
  }
  for (int r = 1; r + 1 < rings; ++r) {
    for (int s = 0; s < segments; ++s) {
      f.row(n++) = Eigen::RowVector3i(ring(r, s), ring(r + 1, s), ring(r + 1, s + 1));
      f.row(n++) = Eigen::RowVector3i(ring(r, s), ring(r + 1, s + 1), ring(r, s + 1));
    }
  }
  return MeshFromArrays(v, f);
}

struct Scene {
  Rig rig = MakeExampleLabRig();
  TriMesh truth = PressedSphere();
  std::vector<DepthMap> depth;
  Scene() {
    const MeshDistanceQuery query(truth);
    SyntheticDepthOptions options;
    options.pixel_stride = 2;
    options.depth_noise_m = 0.0002;
    options.normal_noise_rad = 0.05;
    depth = SyntheticDepthMaps(rig, query, options);
  }
};

const Scene& SharedScene() {
  static const Scene scene;
  return scene;
}

TEST(FusionStage, PressedSphereIsAccurateCompleteWatertightAndFlatOnTheGlass) {
  const Scene& scene = SharedScene();
  ASSERT_EQ(scene.depth.size(), 6u);  // 4 pods above, 2 below
  FusionOptions options;
  const FusionResult fused = FuseDepthMaps(scene.rig, scene.depth, options);
  const FusionSummary& s = fused.summary;
  SCOPED_TRACE(s.FullReport());
  EXPECT_TRUE(s.watertight());
  EXPECT_EQ(ComputeMeshStats(fused.mesh).boundary_edges, 0u);
  EXPECT_LE(fused.mesh.n_faces(), options.cleanup.target_faces);

  const MeshComparison cmp = CompareMeshes(fused.mesh, scene.truth);
  SCOPED_TRACE(cmp.BriefReport());
  EXPECT_LE(cmp.accuracy.median_m, 0.0003);
  EXPECT_LE(cmp.accuracy.p95_m, 0.0010);
  EXPECT_GE(cmp.completeness, 0.95);

  // The contact disc: every vertex inside it (2 mm from its rim) lies on the glass within 0.2 mm,
  // and nothing is below the glass.
  const double disc = std::sqrt(kRadius * kRadius - kCentreZ * kCentreZ) - 0.002;
  size_t on_disc = 0;
  double worst = 0.0, lowest = 1.0;
  for (const auto v : fused.mesh.vertices()) {
    const auto p = fused.mesh.point(v);
    lowest = std::min(lowest, p[2]);
    if (std::hypot(p[0], p[1]) < disc && p[2] < kCentreZ) {
      ++on_disc;
      worst = std::max(worst, std::abs(p[2]));
    }
  }
  EXPECT_GT(on_disc, 50u);
  EXPECT_LE(worst, 0.0002);
  EXPECT_GE(lowest, 0.0);
}

TEST(FusionStage, RejectsUnknownCameraAndEmptyInput) {
  const Scene& scene = SharedScene();
  std::vector<DepthMap> depth = {scene.depth.front()};
  depth[0].camera_id = 999;
  EXPECT_THROW(FuseDepthMaps(scene.rig, depth, FusionOptions{}), NotFound);
  depth[0] = scene.depth.front();
  depth[0].samples.clear();
  EXPECT_THROW(FuseDepthMaps(scene.rig, depth, FusionOptions{}), NotFound);
  FusionOptions bad;
  bad.tsdf.voxel_size_m = -0.001;
  EXPECT_THROW(FuseDepthMaps(scene.rig, scene.depth, bad), InvalidArgument);
}

TEST(FusionStage, VolumeBeyondTheMemoryBoundIsRefused) {
  const Scene& scene = SharedScene();
  FusionOptions options;
  options.tsdf.max_voxels = 1000;
  EXPECT_THROW(FuseDepthMaps(scene.rig, scene.depth, options), FailedPrecondition);
}

}  // namespace
}  // namespace footscan
