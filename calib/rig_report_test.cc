#include "calib/rig_report.h"

#include "calib/example_rigs.h"
#include "core/error.h"

#include <gtest/gtest.h>

namespace footscan {
namespace {

TEST(RigReport, CheckListsEveryCamera) {
  const Rig rig = MakeExampleLabRig();
  const nlohmann::json json = RigCheckJson(rig, "lab.json");
  EXPECT_TRUE(json["valid"].get<bool>());
  EXPECT_EQ(json["num_cameras"].get<int>(), 12);
  ASSERT_EQ(json["cameras"].size(), 12u);
  EXPECT_EQ(json["cameras"][8]["role"].get<std::string>(), "below");
  // A camera under the glass looks up.
  EXPECT_GT(json["cameras"][8]["viewing_direction_in_world"][2].get<double>(), 0.9);
  EXPECT_DOUBLE_EQ(json["plate"]["thickness_m"].get<double>(), 0.012);
  const std::string text = RigCheckText(rig, "lab.json");
  EXPECT_NE(text.find("rig \"lab\" is valid: 12 cameras"), std::string::npos) << text;
  EXPECT_NE(text.find("12.0 mm thick"), std::string::npos) << text;
  for (const RigCamera& camera : rig.cameras) EXPECT_NE(text.find(camera.name), std::string::npos);
}

TEST(RigReport, ProjectThroughTheGlassReportsPixelAndCrossing) {
  const Rig rig = MakeExampleLabRig();
  const Eigen::Vector3d point(-0.08, 0.01, 0.0);  // on the glass under the heel
  const PointProjection p = ProjectPoint(rig, 9, point);
  EXPECT_TRUE(p.visible());
  EXPECT_TRUE(p.through_glass);
  // A point on the top surface is where its ray leaves the glass.
  EXPECT_LT((p.glass_crossing_in_world - point).norm(), 1e-9);
  const nlohmann::json json = PointProjectionJson(p);
  EXPECT_EQ(json["status"].get<std::string>(), "ok");
  EXPECT_NEAR(json["pixel"][0].get<double>(), p.pixel.x(), 1e-12);
  EXPECT_NE(PointProjectionText(p).find("through the glass"), std::string::npos);
}

TEST(RigReport, InvisiblePointsSayWhy) {
  const Rig rig = MakeExampleLabRig();
  const PointProjection under = ProjectPoint(rig, 10, Eigen::Vector3d(0.0, 0.0, -0.05));
  EXPECT_FALSE(under.visible());
  EXPECT_EQ(PointProjectionJson(under)["status"].get<std::string>(), "point_below_glass_top");
  EXPECT_NE(PointProjectionText(under).find("is not visible in camera 10"), std::string::npos);
  // Far outside the field of view: projects, but outside the image.
  const PointProjection aside = ProjectPoint(rig, 1, Eigen::Vector3d(2.0, -2.0, 0.0));
  EXPECT_EQ(aside.status, ProjectionStatus::kOk);
  EXPECT_FALSE(aside.in_image);
  EXPECT_FALSE(PointProjectionJson(aside)["visible"].get<bool>());
  EXPECT_NE(PointProjectionText(aside).find("outside the image"), std::string::npos);
  EXPECT_THROW(ProjectPoint(rig, 99, Eigen::Vector3d::Zero()), NotFound);
}

}  // namespace
}  // namespace footscan
