// Mesh distances: closest points and ray hits on a known sphere, statistics, comparisons.
#include "recon/mesh_distance.h"

#include <gtest/gtest.h>

#include <cmath>

#include "core/error.h"
#include "recon/fusion_stage_synthetic.h"

namespace footscan {
namespace {

constexpr double kR = 0.04;
const Eigen::Vector3d kCentre(0, 0, 0.05);

TriMesh Ball() { return PressedEllipsoid(Eigen::Vector3d::Constant(kR), kCentre.z(), 200, 400); }

TEST(MeshDistance, ClosestPointsAndRayHitsOnASphere) {
  const MeshDistanceQuery query(Ball());
  // Chord error of a 200 x 400 UV sphere of 40 mm: below 5 micrometres.
  const ClosestPoint outside = query.Closest(kCentre + Eigen::Vector3d(0.06, 0, 0));
  EXPECT_NEAR(outside.distance, 0.02, 5e-6);
  EXPECT_NEAR((outside.point - kCentre).norm(), kR, 5e-6);
  const ClosestPoint inside = query.Closest(kCentre + Eigen::Vector3d(0, 0.01, 0.01));
  EXPECT_NEAR(inside.distance, kR - std::sqrt(2.0) * 0.01, 5e-6);
  EXPECT_EQ(query.Closest(kCentre + Eigen::Vector3d(0.1, 0, 0), 0.01).face, -1);

  const auto hit = query.Intersect(Eigen::Vector3d(0, 0, 0.2), -Eigen::Vector3d::UnitZ());
  ASSERT_TRUE(hit);
  EXPECT_NEAR(hit->distance, 0.2 - kCentre.z() - kR, 1e-6);
  EXPECT_GT(hit->normal.z(), 0.99);
  EXPECT_FALSE(query.Intersect(Eigen::Vector3d(0.1, 0, 0.2), -Eigen::Vector3d::UnitZ()));
}

TEST(MeshDistance, SurfaceSamplesLieOnTheSurface) {
  const std::vector<Eigen::Vector3d> samples = SampleSurface(Ball(), 5000, 3);
  ASSERT_EQ(samples.size(), 5000u);
  double mean_z = 0.0;
  for (const auto& p : samples) {
    EXPECT_NEAR((p - kCentre).norm(), kR, 1e-5);
    mean_z += p.z() / samples.size();
  }
  EXPECT_NEAR(mean_z, kCentre.z(), 0.002);  // uniform by area: no pole bias
}

TEST(MeshDistance, StatisticsOfKnownValues) {
  std::vector<double> d;
  for (int i = 1; i <= 100; ++i) d.push_back(i * 1e-4);
  const DistanceStats stats = ComputeDistanceStats(d);
  EXPECT_EQ(stats.count, 100u);
  EXPECT_DOUBLE_EQ(stats.median_m, 51e-4);
  EXPECT_DOUBLE_EQ(stats.p95_m, 96e-4);
  EXPECT_DOUBLE_EQ(stats.max_m, 100e-4);
  EXPECT_NEAR(stats.mean_m, 50.5e-4, 1e-12);
}

TEST(MeshDistance, ComparisonOfShiftedCopies) {
  const TriMesh ball = Ball();
  MeshComparisonOptions options;
  options.num_samples = 20000;
  const MeshComparison same = CompareMeshes(ball, ball, options);
  EXPECT_LT(same.accuracy.max_m, 1e-9);
  EXPECT_DOUBLE_EQ(same.completeness, 1.0);

  TriMesh shifted = ball;
  for (const auto v : shifted.vertices()) shifted.set_point(v, shifted.point(v) + TriMesh::Point(0.002, 0, 0));
  const MeshComparison cmp = CompareMeshes(shifted, ball, options);
  // Distances from a sphere to its copy shifted by s along x: |s cos(angle to x)| up to s.
  EXPECT_LE(cmp.accuracy.max_m, 0.002 + 1e-5);
  EXPECT_NEAR(cmp.accuracy.median_m, 0.001, 1e-4);  // median of |cos| uniform on the sphere: 1/2
  EXPECT_NEAR(cmp.completeness, 0.5, 0.02);         // within 1 mm: |cos| <= 1/2, half the sphere
  EXPECT_THROW(MeshDistanceQuery(VertexMatrix(0, 3), FaceMatrix(0, 3)), InvalidArgument);
}

}  // namespace
}  // namespace footscan
