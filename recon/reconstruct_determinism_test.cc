// A frame's reconstruction depends on its input alone (issues 8 and 11): not on the frames the
// same process reconstructed before it, nor on the thread count. The bug this guards against:
// the multiple-choice decimater drew its samples from the C library's process-wide rand(), so
// `footscan reconstruct --frames 0:2` and `--frames 1:2` gave frameset 1 meshes of 42,670 and
// 42,696 vertices. Meshes are compared bit for bit (fusion level) and byte for byte (the PLY
// files of a whole recorded session).
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "calib/example_rigs.h"
#include "calib/rig_io.h"
#include "core/parallel.h"
#include "recon/fusion_stage.h"
#include "recon/fusion_stage_synthetic.h"
#include "recon/mesh_distance.h"
#include "recon/reconstruct_session.h"
#include "sim/sim_record.h"
#include "sim/sim_scene_file.h"

namespace footscan {
namespace {

namespace fs = std::filesystem;

// Depth maps of a pressed ellipsoid seen by the lab rig's six pods, with noise.
std::vector<DepthMap> EllipsoidDepth(const Rig& rig, const Eigen::Vector3d& semi_axes,
                                     double centre_z, uint64_t seed) {
  const MeshDistanceQuery query(PressedEllipsoid(semi_axes, centre_z, 80, 160));
  SyntheticDepthOptions options;
  options.pixel_stride = 4;
  options.depth_noise_m = 0.0002;
  options.normal_noise_rad = 0.05;
  options.seed = seed;
  return SyntheticDepthMaps(rig, query, options);
}

// Small enough that every frame is decimated (the step that was history-dependent).
FusionOptions SmallMeshOptions() {
  FusionOptions options;
  options.cleanup.target_faces = 4000;
  return options;
}

void ExpectIdentical(const FusionResult& a, const FusionResult& b) {
  ASSERT_EQ(a.mesh.n_vertices(), b.mesh.n_vertices());
  ASSERT_EQ(a.mesh.n_faces(), b.mesh.n_faces());
  EXPECT_TRUE(MeshVertices(a.mesh) == MeshVertices(b.mesh)) << "vertex positions differ";
  EXPECT_TRUE(MeshFaces(a.mesh) == MeshFaces(b.mesh)) << "faces differ";
}

TEST(ReconstructDeterminism, FusedMeshDependsNeitherOnEarlierFramesNorOnThreads) {
  const Rig rig = MakeExampleLabRig();
  const auto first = EllipsoidDepth(rig, {0.05, 0.035, 0.03}, 0.02, 1);
  const auto second = EllipsoidDepth(rig, {0.045, 0.04, 0.035}, 0.025, 2);
  const FusionOptions options = SmallMeshOptions();

  SetNumThreads(2);
  const FusionResult alone = FuseDepthMaps(rig, second, options);
  SCOPED_TRACE(alone.summary.FullReport());
  ASSERT_GT(alone.summary.cleanup.input_faces, 2 * options.cleanup.target_faces);
  EXPECT_LE(alone.mesh.n_faces(), options.cleanup.target_faces);
  EXPECT_TRUE(alone.summary.watertight());

  // After another frame, and with the C library's generator in another state.
  const FusionResult other = FuseDepthMaps(rig, first, options);
  EXPECT_NE(other.mesh.n_vertices(), 0u);
  std::srand(12345);
  for (int i = 0; i < 1000; ++i) (void)std::rand();
  ExpectIdentical(alone, FuseDepthMaps(rig, second, options));

  SetNumThreads(1);
  const FusionResult one_thread = FuseDepthMaps(rig, second, options);
  SetNumThreads(0);
  ExpectIdentical(alone, one_thread);
}

std::string FileBytes(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream bytes;
  bytes << in.rdbuf();
  return bytes.str();
}

// A 2-frameset rocking session of the 12-camera lab rig at 480 x 384 px (the batch tests' scene),
// rendered once per build tree.
fs::path TinySession() {
  const fs::path dir = fs::path(FOOTSCAN_BINARY_DIR) / "testdata" / "reconstruct_determinism_test";
  const fs::path session = dir / "session";
  if (fs::exists(session / "manifest.json")) return session;
  fs::remove_all(session);
  fs::create_directories(dir);
  const nlohmann::json scene = nlohmann::json::parse(R"({
    "format": "footscan-sim-scene", "version": 1, "kind": "foot", "name": "determinism",
    "rig": {"width": 480, "height": 384},
    "render": {"samples_per_axis": 1, "noise": true, "seed": 3},
    "subject": {"side": "right", "seed": 2, "num_betas": 8},
    "motion": {"type": "rocking", "seed": 2, "start_s": 0.25, "frames": 2}
  })");
  RecordSimSession(ParseSimScene(scene, "determinism scene"), session);
  return session;
}

// Below the ~85,000 faces the frames mesh to, so that every frame is decimated; also faster.
constexpr size_t kSessionTargetFaces = 20000;

SessionReconSummary Reconstruct(const fs::path& session, const fs::path& out,
                                const std::string& frames) {
  fs::remove_all(out);
  SessionReconOptions options;
  options.frames = ParseFrameRange(frames);
  options.frames_in_flight = 1;
  options.recon.fusion.cleanup.target_faces = kSessionTargetFaces;
  options.progress = ProgressReporter::Mode::kNever;
  return ReconstructSession(session, ReadRigFile(session / "truth" / "rig.json"), out, options);
}

TEST(ReconstructDeterminism, SessionFrameIsTheSameWhateverRanBeforeIt) {
  const fs::path session = TinySession();
  ASSERT_TRUE(fs::exists(session / "manifest.json"));
  const fs::path root = session.parent_path();
  SetNumThreads(2);
  const SessionReconSummary both = Reconstruct(session, root / "frames-0-2", "0:2");
  const SessionReconSummary second = Reconstruct(session, root / "frames-1-2", "1:2");
  SetNumThreads(1);
  const SessionReconSummary one_thread = Reconstruct(session, root / "frames-1-2-t1", "1:2");
  SetNumThreads(0);
  ASSERT_EQ(both.num_ok, 2u);
  ASSERT_EQ(second.num_ok, 1u);
  ASSERT_EQ(one_thread.num_ok, 1u);
  const std::string mesh = both.records[1].mesh_file;
  ASSERT_EQ(mesh, second.records[0].mesh_file);
  const std::string bytes = FileBytes(root / "frames-0-2" / "frames" / mesh);
  // Decimation ran (it stops at the target, a face or two below it at a boundary).
  EXPECT_LE(both.records[1].summary.num_faces, kSessionTargetFaces);
  EXPECT_GE(both.records[1].summary.num_faces, kSessionTargetFaces - 2);
  EXPECT_TRUE(bytes == FileBytes(root / "frames-1-2" / "frames" / mesh))
      << "frameset 1 after frameset 0 differs from frameset 1 alone";
  EXPECT_TRUE(bytes == FileBytes(root / "frames-1-2-t1" / "frames" / mesh))
      << "frameset 1 on 1 thread differs from 2 threads";
  EXPECT_EQ(both.records[1].summary.num_vertices, second.records[0].summary.num_vertices);
  EXPECT_EQ(both.records[1].summary.consistent_samples,
            second.records[0].summary.consistent_samples);
}

}  // namespace
}  // namespace footscan
