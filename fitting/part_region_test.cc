#include "fitting/part_region.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>

#include "core/error.h"

namespace footscan {
namespace {

// Joints 0 (root) -> 1 -> 2 and 0 -> 3; vertex v is skinned mostly to joint v % 4.
SuprModel ChainModel() {
  SuprModel model;
  model.name = "chain";
  model.parents = {-1, 0, 1, 0};
  model.v_template = VertexMatrix::Zero(8, 3);
  model.weights = Eigen::MatrixXd::Zero(8, 4);
  for (int v = 0; v < 8; ++v) {
    model.weights(v, v % 4) = 0.7;
    model.weights(v, (v + 1) % 4) = 0.3;
  }
  return model;
}

TEST(PartRegion, VerticesOfASubtreeByStrongestWeight) {
  const SuprModel model = ChainModel();
  EXPECT_EQ(VerticesSkinnedBelow(model, 1), (std::vector<int>{1, 2, 5, 6}));
  EXPECT_EQ(VerticesSkinnedBelow(model, 3), (std::vector<int>{3, 7}));
  EXPECT_EQ(VerticesSkinnedBelow(model, 0).size(), 8u);
}

TEST(PartRegion, RootJointByNameThenBySmplxIndex) {
  SuprModel model = ChainModel();
  model.joint_names = {"pelvis", "right_ankle", "right_foot", "left_ankle"};
  EXPECT_EQ(PartRootJoint(model, BodyPart::kFootRight), 1);
  EXPECT_EQ(PartRootJoint(model, BodyPart::kFootLeft), 3);
  model.joint_names.clear();
  try {  // 4 joints without names cannot hold SMPL-X's right ankle (joint 8)
    PartRootJoint(model, BodyPart::kFootRight);
    FAIL();
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("--vertices"), std::string::npos) << e.what();
  }
  model.parents.resize(22, 0);
  EXPECT_EQ(PartRootJoint(model, BodyPart::kHandLeft), 20);
  EXPECT_EQ(BodyPartName(ParseBodyPart("hand-right")), "hand-right");
  EXPECT_THROW(ParseBodyPart("knee"), InvalidArgument);
}

TEST(PartRegion, VertexListFile) {
  const auto path = std::filesystem::temp_directory_path() /
                    ("footscan_vertices_" + std::to_string(::getpid()) + ".txt");
  std::ofstream(path) << "# SUPR-Foot vertex selection\n3, 4 5\n\n10\n";
  EXPECT_EQ(ReadVertexList(path.string()), (std::vector<int>{3, 4, 5, 10}));
  std::ofstream(path) << "1 2\n3 x7\n";
  try {
    ReadVertexList(path.string());
    FAIL();
  } catch (const ParseError& e) {
    EXPECT_NE(std::string(e.what()).find("line 2"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("'x7'"), std::string::npos) << e.what();
  }
  std::ofstream(path) << "# nothing\n";
  EXPECT_THROW(ReadVertexList(path.string()), ParseError);
  std::filesystem::remove(path);
}

}  // namespace
}  // namespace footscan
