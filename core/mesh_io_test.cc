#include "core/mesh_io.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>

#include "core/error.h"

namespace footscan {
namespace {

// A closed tetrahedron with outward faces, edges 0.1 m.
TriMesh Tetrahedron() {
  VertexMatrix vertices(4, 3);
  vertices << 0, 0, 0, 0.1, 0, 0, 0, 0.1, 0, 0, 0, 0.1;
  FaceMatrix faces(4, 3);
  faces << 0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3;
  return MeshFromArrays(vertices, faces);
}

class MeshIoTest : public ::testing::TestWithParam<std::string> {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() / ("footscan_mesh_" + std::to_string(::getpid()));
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::filesystem::path dir_;
};

TEST(Mesh, StatsOfTetrahedron) {
  const MeshStats stats = ComputeMeshStats(Tetrahedron());
  EXPECT_EQ(stats.num_vertices, 4u);
  EXPECT_EQ(stats.num_faces, 4u);
  EXPECT_EQ(stats.boundary_edges, 0u);
  EXPECT_NEAR(stats.volume_m3, 0.1 * 0.1 * 0.1 / 6.0, 1e-15);  // outward orientation: positive
  const double area = 3 * 0.5 * 0.01 + std::sqrt(3.0) / 4 * 2 * 0.01;
  EXPECT_NEAR(stats.area_m2, area, 1e-15);
  EXPECT_NEAR(stats.max.x(), 0.1, 1e-15);
}

TEST(Mesh, BadFaceIndexIsNamed) {
  VertexMatrix vertices(3, 3);
  vertices.setZero();
  FaceMatrix faces(1, 3);
  faces << 0, 1, 3;
  try {
    MeshFromArrays(vertices, faces);
    FAIL() << "expected InvalidArgument";
  } catch (const InvalidArgument& e) {
    EXPECT_STREQ(e.what(), "face 0 corner 2 = 3: must be in [0, 3)");
  }
}

TEST_P(MeshIoTest, WriteThenReadKeepsGeometry) {
  const TriMesh mesh = Tetrahedron();
  for (const bool binary : {true, false}) {
    const auto path = dir_ / ("tet" + std::string(binary ? "_bin" : "_ascii") + GetParam());
    WriteMesh(path, mesh, MeshWriteOptions{.binary = binary});
    const TriMesh read = ReadMesh(path);
    ASSERT_EQ(read.n_faces(), mesh.n_faces()) << path;
    const MeshStats a = ComputeMeshStats(mesh), b = ComputeMeshStats(read);
    // STL binary stores float32: 1e-7 m is well below any accuracy the project reports.
    EXPECT_NEAR(a.volume_m3, b.volume_m3, 1e-9) << path;
    EXPECT_NEAR(a.area_m2, b.area_m2, 1e-7) << path;
    EXPECT_LT((a.max - b.max).norm(), 1e-6) << path;
  }
}

INSTANTIATE_TEST_SUITE_P(Formats, MeshIoTest, ::testing::Values(".ply", ".obj", ".stl"));

TEST(MeshIo, ErrorsNameTheFile) {
  const auto dir = std::filesystem::temp_directory_path();
  EXPECT_THROW(ReadMesh(dir / "no_such_mesh.ply"), IoError);
  EXPECT_THROW(ReadMesh(dir / "mesh.xyz"), InvalidArgument);
  const auto garbage = dir / ("footscan_garbage_" + std::to_string(::getpid()) + ".ply");
  std::ofstream(garbage) << "ply\nformat ascii 1.0\nelement vertex 99999\nend_header\n1 2\n";
  try {
    ReadMesh(garbage);
    ADD_FAILURE() << "expected ParseError";
  } catch (const ParseError& e) {
    EXPECT_NE(std::string(e.what()).find(garbage.string()), std::string::npos);
  }
  std::filesystem::remove(garbage);
}

}  // namespace
}  // namespace footscan
