#include "calib/rig_io.h"

#include "calib/example_rigs.h"
#include "core/error.h"
#include "core/json_io.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <string>

namespace footscan {
namespace {

const std::filesystem::path kLabRigFile =
    std::filesystem::path(FOOTSCAN_SOURCE_DIR) / "tests/data/rigs/lab.json";

class RigIoTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("footscan_rig_io_test_" + std::to_string(::getpid()));
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }

  // Writes the lab rig with `edit` applied to its JSON and returns the error of reading it.
  std::string ReadError(const std::function<void(nlohmann::json&)>& edit) {
    nlohmann::json json = RigToJson(MakeExampleLabRig());
    edit(json);
    const std::filesystem::path path = dir_ / "edited.json";
    WriteJsonFileAtomic(path, json);
    try {
      ReadRigFile(path);
    } catch (const ParseError& error) {
      EXPECT_EQ(error.file(), path.string());
      return error.what();
    }
    ADD_FAILURE() << "no error for " << json.dump().substr(0, 200);
    return "";
  }

  std::filesystem::path dir_;
};

void ExpectSameRig(const Rig& a, const Rig& b) {
  EXPECT_EQ(a.name, b.name);
  EXPECT_EQ(a.trigger.name, b.trigger.name);
  EXPECT_EQ(a.trigger.frame_rate_hz, b.trigger.frame_rate_hz);
  ASSERT_EQ(a.plate.has_value(), b.plate.has_value());
  if (a.plate) {
    EXPECT_EQ(a.plate->normal, b.plate->normal);
    EXPECT_EQ(a.plate->offset_m, b.plate->offset_m);
    EXPECT_EQ(a.plate->thickness_m, b.plate->thickness_m);
    EXPECT_EQ(a.plate->refractive_index, b.plate->refractive_index);
    EXPECT_EQ(a.plate->size_x_m, b.plate->size_x_m);
    EXPECT_EQ(a.plate->size_y_m, b.plate->size_y_m);
  }
  ASSERT_EQ(a.cameras.size(), b.cameras.size());
  for (size_t i = 0; i < a.cameras.size(); ++i) {
    const RigCamera& x = a.cameras[i];
    const RigCamera& y = b.cameras[i];
    EXPECT_EQ(x.id, y.id);
    EXPECT_EQ(x.name, y.name);
    EXPECT_EQ(x.role, y.role);
    EXPECT_EQ(x.pod, y.pod);
    EXPECT_EQ(x.width, y.width);
    EXPECT_EQ(x.height, y.height);
    EXPECT_EQ(x.model, y.model);
    EXPECT_EQ(x.intrinsics, y.intrinsics) << x.name;
    // Bit-exact: doubles are written with round-trip precision.
    EXPECT_EQ(x.cam_from_world.rotation.coeffs(), y.cam_from_world.rotation.coeffs()) << x.name;
    EXPECT_EQ(x.cam_from_world.translation, y.cam_from_world.translation) << x.name;
  }
}

TEST_F(RigIoTest, SaveThenLoadGivesTheSameRig) {
  const Rig rig = MakeExampleLabRig();
  const std::filesystem::path path = dir_ / "lab.json";
  WriteRigFile(path, rig);
  ExpectSameRig(ReadRigFile(path), rig);
}

TEST_F(RigIoTest, RigWithoutPlateRoundTrips) {
  Rig rig = MakeExampleLabRig();
  rig.cameras.resize(8);  // the cameras above the glass only
  rig.plate.reset();
  const std::filesystem::path path = dir_ / "above.json";
  WriteRigFile(path, rig);
  const Rig loaded = ReadRigFile(path);
  EXPECT_FALSE(loaded.plate.has_value());
  ExpectSameRig(loaded, rig);
}

// tests/data/rigs/lab.json is MakeExampleLabRig() written out. Regenerate it after changing
// the generator with: FOOTSCAN_REGENERATE_RIGS=1 build/<dir>/tests/calib_rig_io_test
TEST_F(RigIoTest, CheckedInLabRigFileMatchesTheGenerator) {
  if (std::getenv("FOOTSCAN_REGENERATE_RIGS") != nullptr) {
    WriteRigFile(kLabRigFile, MakeExampleLabRig());
  }
  ExpectSameRig(ReadRigFile(kLabRigFile), MakeExampleLabRig());
}

TEST_F(RigIoTest, ErrorsNameTheFileTheFieldAndTheExpectation) {
  EXPECT_NE(ReadError([](auto& j) {
              j["cameras"][2]["intrinsics"]["fx"] = -1700.0;
            }).find("/cameras/2/intrinsics/fx: must be > 0, got -1700"),
            std::string::npos);
  EXPECT_NE(ReadError([](auto& j) {
              j["plate"]["normal"] = {0.0, 0.0, 1.2};
            }).find("/plate/normal: must be a unit vector"),
            std::string::npos);
  EXPECT_NE(ReadError([](auto& j) {
              j["cameras"][5]["id"] = 1;
            }).find("/cameras/5/id: duplicate camera id 1"),
            std::string::npos);
  EXPECT_NE(ReadError([](auto& j) {
              j["cameras"][6]["name"] = j["cameras"][0]["name"];
            }).find("/cameras/6/name: duplicate camera name"),
            std::string::npos);
  EXPECT_NE(ReadError([](auto& j) {
              j.erase("plate");
            }).find("/cameras/8/role: is \"below\" but the rig has no \"plate\""),
            std::string::npos);
  EXPECT_NE(ReadError([](auto& j) {
              j["plate"]["thickness_m"] = -0.012;
            }).find("/plate/thickness_m: must be > 0, got -0.012"),
            std::string::npos);
  EXPECT_NE(ReadError([](auto& j) {
              j["plate"]["refractive_index"] = 0.9;
            }).find("/plate/refractive_index: must be > 1"),
            std::string::npos);
  EXPECT_NE(ReadError([](auto& j) {
              j["cameras"][9]["cam_from_world"]["translation_m"] = {0.0, 0.0, -0.5};
            }).find("/cameras/9/cam_from_world: puts a \"below\" camera"),
            std::string::npos);
  EXPECT_NE(ReadError([](auto& j) {
              j["cameras"][0]["role"] = "sideways";
            }).find("/cameras/0/role: expected \"above\" or \"below\", got \"sideways\""),
            std::string::npos);
  EXPECT_NE(
      ReadError([](auto& j) { j["cameras"][1]["intrinsics"]["focall"] = 1.0; }).find("focall"),
      std::string::npos);
  EXPECT_NE(ReadError([](auto& j) {
              j["cameras"][1]["intrinsics"]["cx"] = "639.5";
            }).find("/cameras/1/intrinsics/cx: expected a number, got"),
            std::string::npos);
  EXPECT_NE(ReadError([](auto& j) {
              j["cameras"][3]["intrinsics"].erase("k2");
            }).find("/cameras/3/intrinsics/k2: missing (required)"),
            std::string::npos);
  EXPECT_NE(ReadError([](auto& j) {
              j["cameras"][4]["cam_from_world"]["rotation_xyzw"] = {0.0, 0.0, 0.0, 2.0};
            }).find("/cameras/4/cam_from_world/rotation_xyzw: expected a unit quaternion"),
            std::string::npos);
  EXPECT_NE(ReadError([](auto& j) {
              j["cameras"][0]["image_size"] = {1280, 0};
            }).find("/cameras/0/image_size: must be two integers > 0"),
            std::string::npos);
  EXPECT_NE(ReadError([](auto& j) {
              j["cameras"][0]["intrinsics"]["cx"] = 5000.0;
            }).find("/cameras/0/intrinsics/cx: must lie in the image"),
            std::string::npos);
  EXPECT_NE(ReadError([](auto& j) {
              j["cameras"][0]["model"] = "fisheye";
            }).find("/cameras/0/model: must be \"pinhole_brown_conrady\""),
            std::string::npos);
  EXPECT_NE(ReadError([](auto& j) {
              j["trigger"]["frame_rate_hz"] = 0.0;
            }).find("/trigger/frame_rate_hz: must be > 0"),
            std::string::npos);
  EXPECT_NE(ReadError([](auto& j) { j["version"] = 2; }).find("/version: expected 1, got 2"),
            std::string::npos);
  EXPECT_NE(ReadError([](auto& j) {
              j["format"] = "footscan-session";
            }).find("/format: expected \"footscan-rig\""),
            std::string::npos);
  EXPECT_NE(ReadError([](auto& j) {
              j["cameras"] = nlohmann::json::array();
            }).find("/cameras: must list at least one camera"),
            std::string::npos);
}

TEST_F(RigIoTest, SyntaxErrorsAndMissingFilesAreReported) {
  const std::filesystem::path path = dir_ / "broken.json";
  std::ofstream(path) << "{\"format\": \"footscan-rig\", \"version\": 1,,}";
  EXPECT_THROW(ReadRigFile(path), ParseError);
  EXPECT_THROW(ReadRigFile(dir_ / "missing.json"), IoError);
}

TEST_F(RigIoTest, InvalidRigsAreNeverWritten) {
  Rig rig = MakeExampleLabRig();
  rig.cameras[0].intrinsics.fy = 0.0;
  EXPECT_THROW(WriteRigFile(dir_ / "bad.json", rig), InvalidArgument);
  EXPECT_FALSE(std::filesystem::exists(dir_ / "bad.json"));
}

TEST(Rig, LookupAndProjectByCameraId) {
  const Rig rig = MakeExampleLabRig();
  EXPECT_EQ(rig.Camera(9).name, "below-heel-a");
  try {
    rig.Camera(42);
    FAIL() << "camera 42 found";
  } catch (const NotFound& error) {
    EXPECT_NE(std::string(error.what()).find("no camera with id 42"), std::string::npos);
  }
  // Cameras above project like pinholes; cameras below through the glass.
  const Eigen::Vector3d point(0.05, 0.01, 0.0);
  const RigCamera& above = rig.Camera(1);
  EXPECT_LT((rig.Project(1, point).pixel -
             above.Pinhole().ProjectFromCam(above.cam_from_world * point).pixel)
                .norm(),
            1e-12);
  const RigCamera& below = rig.Camera(11);
  const RefractiveCamera refractive(below.Pinhole(), below.cam_from_world, *rig.plate);
  EXPECT_LT((rig.Project(11, point).pixel - refractive.Project(point).pixel).norm(), 1e-12);
}

TEST(Rig, CheckThrowsNamingTheField) {
  Rig rig = MakeExampleLabRig();
  rig.cameras[3].intrinsics.fx = -5.0;
  try {
    rig.Check();
    FAIL() << "invalid rig accepted";
  } catch (const InvalidArgument& error) {
    EXPECT_NE(std::string(error.what()).find("/cameras/3/intrinsics/fx: must be > 0, got -5"),
              std::string::npos)
        << error.what();
  }
}

}  // namespace
}  // namespace footscan
