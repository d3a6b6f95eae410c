// The COLMAP backend: the dense-workspace array format read back, and a round trip through
// `colmap stereo_fusion` and `colmap poisson_mesher` on a small scene whose truth is known.
#include "recon/colmap_backend.h"

#include <fmt/format.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>

#include "calib/example_rigs.h"
#include "calib/rig_layout.h"
#include "core/error.h"
#include "core/file_util.h"
#include "core/mesh_io.h"
#include "recon/fusion_stage_synthetic.h"
#include "recon/mesh_distance.h"

namespace footscan {
namespace {

std::filesystem::path TempDir(const std::string& name) {
  const auto dir = std::filesystem::temp_directory_path() /
                   fmt::format("footscan-colmap-test-{}-{}", name, ::getpid());
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

TEST(ColmapArray, RoundTripsInColmapsLayout) {
  const auto dir = TempDir("array");
  ColmapArray array{3, 2, 2, std::vector<float>(12)};
  for (size_t i = 0; i < array.data.size(); ++i) array.data[i] = static_cast<float>(i) * 0.5f;
  WriteColmapArray(dir / "a.bin", array);
  const std::string bytes = ReadFileToString(dir / "a.bin");
  EXPECT_EQ(bytes.substr(0, 6), "3&2&2&");
  EXPECT_EQ(bytes.size(), 6u + 12u * sizeof(float));
  const ColmapArray back = ReadColmapArray(dir / "a.bin");
  EXPECT_EQ(back.width, 3);
  EXPECT_EQ(back.height, 2);
  EXPECT_EQ(back.channels, 2);
  EXPECT_EQ(back.data, array.data);
  // Channel planes, each row after row: (row 1, col 2, channel 1) is element (1*2 + 1)*3 + 2.
  EXPECT_FLOAT_EQ(back.at(1, 2, 1), 11 * 0.5f);

  WriteFileAtomic(dir / "bad.bin", "3&x&1&0000");
  EXPECT_THROW(ReadColmapArray(dir / "bad.bin"), ParseError);
  WriteFileAtomic(dir / "short.bin", "3&2&1&0000");
  EXPECT_THROW(ReadColmapArray(dir / "short.bin"), ParseError);
  EXPECT_THROW(ReadColmapArray(dir / "missing.bin"), IoError);
  std::filesystem::remove_all(dir);
}

// The lab rig's layout with small images, so that the round trip stays fast.
Rig SmallLabRig() {
  LabRigOptions options;
  options.width = 320;
  options.height = 256;
  options.focal_px = 425.0;
  return MakeLabRig(options);
}

TEST(ColmapBackend, FusesAndMeshesAKnownSurface) {
  const Rig rig = SmallLabRig();
  const TriMesh truth = PressedEllipsoid(Eigen::Vector3d(0.05, 0.035, 0.03), 0.02);
  const MeshDistanceQuery truth_query(truth);
  SyntheticDepthOptions depth_options;
  depth_options.pixel_stride = 1;
  const std::vector<DepthMap> depth = SyntheticDepthMaps(rig, truth_query, depth_options);

  ColmapBackendOptions options;
  options.workspace_dir = TempDir("scene");
  options.poisson_depth = 7;
  options.poisson_trim = 0.0;
  const ColmapResult result = RunColmapBackend(rig, depth, options);
  SCOPED_TRACE(result.summary.BriefReport());
  std::printf("%s\n", result.summary.BriefReport().c_str());
  EXPECT_EQ(result.summary.num_views, 6u);
  EXPECT_GT(result.summary.fused_points, 3000u);

  // COLMAP's back-projection of the splatted depth lands on the true surface.
  const TriMesh fused = ReadMesh(options.workspace_dir / "fused.ply");
  std::vector<Eigen::Vector3d> points;
  for (const auto v : fused.vertices()) {
    const auto p = fused.point(v);
    points.emplace_back(p[0], p[1], p[2]);
  }
  const DistanceStats fused_error = ComputeDistanceStats(DistancesToMesh(truth_query, points));
  SCOPED_TRACE(fused_error.BriefReport());
  EXPECT_LE(fused_error.median_m, 0.00005);
  EXPECT_LE(fused_error.p95_m, 0.0002);

  const MeshComparison cmp = CompareMeshes(result.mesh, truth);
  SCOPED_TRACE(cmp.BriefReport());
  EXPECT_LE(cmp.accuracy.median_m, 0.0005);
  EXPECT_GE(cmp.completeness, 0.9);
  std::filesystem::remove_all(options.workspace_dir);
}

TEST(ColmapBackend, MissingExecutableIsAClearError) {
  const Rig rig = SmallLabRig();
  const TriMesh truth = PressedEllipsoid(Eigen::Vector3d(0.03, 0.03, 0.03), 0.02, 40, 80);
  const MeshDistanceQuery truth_query(truth);
  SyntheticDepthOptions depth_options;
  depth_options.pixel_stride = 16;
  const std::vector<DepthMap> depth = SyntheticDepthMaps(rig, truth_query, depth_options);
  ColmapBackendOptions options;
  options.colmap_executable = "/nonexistent/colmap";
  try {
    RunColmapBackend(rig, depth, options);
    FAIL() << "expected an Error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/colmap"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("install-deps"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace footscan
