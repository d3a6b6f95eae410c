#include "sim/ground_truth.h"

#include <gtest/gtest.h>

#include <fstream>

#include "core/error.h"
#include "core/mesh_io.h"
#include "sim/rig_layouts.h"

namespace footscan {
namespace {

std::filesystem::path TempDir(const std::string& name) {
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / ("footscan_truth_test_" + name);
  std::filesystem::remove_all(dir);
  return dir;
}

GroundTruth SmallTruth() {
  RigLayoutOptions layout;
  layout.above_projectors = 0;
  layout.below_projectors = 0;
  GroundTruth truth;
  truth.rig = MakeRigLayout(layout).rig;
  const Subject subject = MakeSubject(SubjectOptions{});
  truth.subject = MakeTruthSubject(subject);
  MotionOptions options;
  options.type = MotionType::kRocking;
  options.duration_s = 3.0 / 60.0;
  const Motion motion = MakeMotion(options);
  for (size_t k = 0; k < motion.frames.size(); ++k) {
    const FootFrame foot = SimulateFootFrame(subject, motion.frames[k]);
    truth.framesets.push_back(MakeTruthFrameset(static_cast<frameset_id_t>(k), motion.frames[k],
                                                foot, subject.subdivision->fine_faces));
  }
  return truth;
}

TEST(GroundTruth, WriteAndReadBack) {
  const GroundTruth truth = SmallTruth();
  const std::filesystem::path dir = TempDir("roundtrip");
  WriteGroundTruth(dir, truth);
  const GroundTruth back = ReadGroundTruth(dir);
  EXPECT_EQ(back.rig.cameras.size(), truth.rig.cameras.size());
  EXPECT_EQ(back.subject.name, truth.subject.name);
  EXPECT_EQ(back.subject.num_fine_vertices, 4151);
  ASSERT_EQ(back.framesets.size(), 3u);
  for (size_t k = 0; k < 3; ++k) {
    const TruthFrameset& a = truth.framesets[k];
    const TruthFrameset& b = back.framesets[k];
    EXPECT_EQ(b.frameset, a.frameset);
    EXPECT_EQ(b.time_s, a.time_s);
    EXPECT_EQ(b.params.pose, a.params.pose);
    EXPECT_EQ(b.params.betas, a.params.betas);
    EXPECT_LT(RotationDistance(b.world_from_model, a.world_from_model), 1e-12);
    EXPECT_EQ(b.model_contact, a.model_contact);
    EXPECT_EQ(b.fine_contact, a.fine_contact);
    EXPECT_EQ(b.fine_faces, a.fine_faces);
    // PLY stores float32: 0.3 m to better than 1e-6 m; the glass plane z = 0 exactly.
    EXPECT_LT((b.fine_vertices - a.fine_vertices).cwiseAbs().maxCoeff(), 1e-6);
    // The shank (version 3) reads back and welds onto the foot: one closed surface.
    ASSERT_GT(a.shank_vertices.rows(), 0);
    ASSERT_EQ(b.shank_vertices.rows(), a.shank_vertices.rows());
    EXPECT_EQ(b.shank_faces, a.shank_faces);
    EXPECT_LT((b.shank_vertices - a.shank_vertices).cwiseAbs().maxCoeff(), 1e-6);
    VertexMatrix surface_vertices;
    FaceMatrix surface_faces;
    TrueSurface(b, surface_vertices, surface_faces);
    EXPECT_EQ(surface_faces.rows(), b.fine_faces.rows() + b.shank_faces.rows());
    EXPECT_EQ(surface_vertices.rows(), b.fine_vertices.rows() + b.shank_vertices.rows() - 60);
    EXPECT_THROW(SingleBoundaryLoop(surface_faces), FailedPrecondition);  // closed
    for (int v = 0; v < b.fine_vertices.rows(); ++v) {
      ASSERT_GE(b.fine_vertices(v, 2), 0.0);
      if (b.fine_contact[v]) {
        EXPECT_LE(b.fine_vertices(v, 2), kContactEpsilonM);
      }
    }
  }
  std::filesystem::remove_all(dir);
}

TEST(GroundTruth, SameSeedSameBytes) {
  const std::filesystem::path a = TempDir("a"), b = TempDir("b");
  WriteGroundTruth(a, SmallTruth());
  WriteGroundTruth(b, SmallTruth());
  for (const char* file : {"truth.json", "rig.json", "framesets/000002.json", "framesets/000002.ply",
                           "framesets/000002-shank.ply"}) {
    std::ifstream fa(a / file, std::ios::binary), fb(b / file, std::ios::binary);
    const std::string sa((std::istreambuf_iterator<char>(fa)), {});
    const std::string sb((std::istreambuf_iterator<char>(fb)), {});
    EXPECT_FALSE(sa.empty()) << file;
    EXPECT_EQ(sa, sb) << file;
  }
  std::filesystem::remove_all(a);
  std::filesystem::remove_all(b);
}

TEST(GroundTruth, BadFilesNameTheField) {
  const std::filesystem::path dir = TempDir("bad");
  WriteGroundTruth(dir, SmallTruth());
  std::ofstream(dir / "framesets/000001.json")
      << R"({"frameset": 1, "time_s": 0.1, "mesh": "000001.ply", "params": {"pose": [0],
      "betas": [], "trans": [0, 0, 0]}, "world_from_model": {"rotation_xyzw": [0, 0, 0, 1],
      "translation": [0, 0, 0]}, "load": {"load_fraction": 0.5, "com_fraction": 0.5},
      "contact_model_vertices": [999], "contact_fine_vertices": []})";
  try {
    ReadGroundTruth(dir);
    ADD_FAILURE();
  } catch (const ParseError& error) {
    const std::string message = error.what();
    EXPECT_NE(message.find("000001.json"), std::string::npos) << message;
    EXPECT_NE(message.find("/contact_model_vertices/0"), std::string::npos) << message;
  }
  // A shank that does not start on the foot's leg cut.
  WriteGroundTruth(dir, SmallTruth());
  {
    TruthFrameset moved = SmallTruth().framesets[2];
    moved.shank_vertices.col(2).array() += 0.01;
    WriteMesh(dir / "framesets/000002-shank.ply", MeshFromArrays(moved.shank_vertices, moved.shank_faces));
  }
  try {
    ReadGroundTruth(dir);
    ADD_FAILURE();
  } catch (const ParseError& error) {
    const std::string message = error.what();
    EXPECT_NE(message.find("000002-shank.ply"), std::string::npos) << message;
    EXPECT_NE(message.find("leg-cut loop"), std::string::npos) << message;
  }
  std::ofstream(dir / "truth.json") << R"({"format": "footscan-sim-truth", "version": 7})";
  EXPECT_THROW(ReadGroundTruth(dir), ParseError);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace footscan
