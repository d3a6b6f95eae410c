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

// Inputs found by fuzz/mesh_ply_fuzz and fuzz/mesh_obj_fuzz (fuzz/corpus/ keeps them): OpenMesh
// looped forever on the first and read out of bounds on the OBJ ones; each is now a ParseError
// naming the file and the line.
TEST(MeshIo, MalformedFilesFoundByFuzzingAreParseErrors) {
  const auto dir = std::filesystem::temp_directory_path() /
                   ("footscan_mesh_fuzzed_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const std::string tetra_vertices = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\n";
  const std::string ply_head = "ply\nformat ascii 1.0\n";
  const std::string ply_vertex = "property float x\nproperty float y\nproperty float z\n";
  struct Case {
    std::string name, contents, expected;
  };
  const Case cases[] = {
      {"count.ply", ply_head + "element vertex rp\n" + ply_vertex + "end_header\n0 0 0\n",
       "line 3 (byte offset 21): expected 'element <name> <count>' with a non-negative integer"},
      {"huge.ply",
       "ply\nformat binary_little_endian 1.0\nelement vertex 1000000000\n" + ply_vertex +
           "end_header\n" + std::string(24, '\0'),
       "element vertex declares 1000000000 records of at least 12 bytes, but the file has 24"},
      {"keyword.ply", ply_head + "element vertex 1\npropmrty float x\nend_header\n0\n",
       "line 4 (byte offset 38): unknown header line 'propmrty float x'"},
      {"header.ply", ply_head + "element vertex 1\n" + ply_vertex, "no end_header line"},
      {"zero.obj", tetra_vertices + "vn 0 0 1\nf 1 3 2\nf 0//1 2//1 4//1\n",
       "line 7 (byte offset 49): face vertex index '0' must be a non-zero integer"},
      {"past.obj", tetra_vertices + "f 1 2 5\n", "face vertex index '5'"},
      {"normal.obj", tetra_vertices + "vn 0 0 1\nf 1//1 2//2 3//1\n", "face normal index '2'"},
      {"back.obj", tetra_vertices + "f -1 -2 -5\n", "face vertex index '-5'"},
      {"colour.obj", "v 0 0 15 0 150 .0\n", "vertex colour component '150' must be a number"},
      {"vc.obj", tetra_vertices + "vc 0 2 0\n", "line 5 (byte offset 32): vertex colour component '2'"},
      // OpenMesh skipped the unreadable vertex but counted it, so "4" meant a vertex past the
      // end and set_normal wrote out of bounds (ASan heap overflow).
      {"skipped.obj", "v 0 0 0\nvn 0 0 1\nv 1 0 0\nv 0 1 x\nv 0 0 1\nf 1//1 2//1 4//1\n",
       "line 4 (byte offset 25): a 'v' line must start with three numbers"},
      {"normal-line.obj", tetra_vertices + "vn 0 \"1 0\nf 1//1 2//1 3//1\n",
       "line 5 (byte offset 32): a 'vn' line must start with three numbers"},
      // OpenMesh splits on every isspace() character: "f\v1 2 5" is a face line for it.
      {"vtab.obj", tetra_vertices + "f\v1 2 5\n", "line 5 (byte offset 32): face vertex index '5'"},
  };
  for (const Case& c : cases) {
    const auto path = dir / c.name;
    std::ofstream(path, std::ios::binary) << c.contents;
    try {
      ReadMesh(path);
      ADD_FAILURE() << c.name << ": expected a ParseError";
    } catch (const ParseError& e) {
      const std::string message = e.what();
      EXPECT_NE(message.find(path.string()), std::string::npos) << message;
      EXPECT_NE(message.find(c.expected), std::string::npos) << c.name << ": " << message;
    }
  }
  // The input mesh_obj_fuzz found (kept in its corpus): line 6 is "v 0.0000000000 0.10us000015 ...".
  const auto found = std::filesystem::path(FOOTSCAN_SOURCE_DIR) /
                     "fuzz/corpus/mesh_obj_fuzz/asan-set-normal-heap-overflow";
  std::filesystem::copy_file(found, dir / "found.obj");
  try {
    ReadMesh(dir / "found.obj");
    ADD_FAILURE() << "found.obj: expected a ParseError";
  } catch (const ParseError& e) {
    EXPECT_NE(std::string(e.what()).find("line 6 (byte offset 193): a 'v' line must start with "
                                         "three numbers"),
              std::string::npos)
        << e.what();
  }
  // Colours in range, tabs between numbers and a fourth (w) coordinate are still read.
  std::ofstream(dir / "colours.obj") << "v 0 0 0 0.5 0.25 1\nv\t1 0 0\nv 0 1 0 1.0\nvc 1 1 1\n"
                                     << "f 1 2 3\n";
  EXPECT_EQ(ReadMesh(dir / "colours.obj").n_faces(), 1u);
  // Relative (negative) OBJ indices are valid and still read.
  std::ofstream(dir / "relative.obj") << tetra_vertices << "f -4 -2 -3\nf 1 2 4\n";
  EXPECT_EQ(ReadMesh(dir / "relative.obj").n_faces(), 2u);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace footscan
