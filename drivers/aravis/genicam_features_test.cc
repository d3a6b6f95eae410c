// Feature-name fallbacks resolved on real and reference GenICam descriptions, offline (no
// device: availability is not evaluated).
#include "drivers/aravis/genicam_features.h"

#include <gtest/gtest.h>

#include <fstream>
#include <sstream>
#include <string>

namespace footscan {
namespace {

// Parses a GenICam XML file into an ArvGc without a device (owned by the caller).
ArvGc* LoadGenicam(const std::string& path) {
  std::ifstream file(path, std::ios::binary);
  EXPECT_TRUE(file.good()) << path << " is missing (tests/data/genicam-xml of the source tree)";
  std::stringstream text;
  text << file.rdbuf();
  const std::string xml = text.str();
  return arv_gc_new(nullptr, xml.data(), xml.size());
}

// The XML files are copied into the project with their README (sources and licences).
const std::string kXmlDir = std::string(FOOTSCAN_SOURCE_DIR) + "/tests/data/genicam-xml/";

TEST(GenicamFeaturesTest, AravisFakeCameraUsesSfnc1Names) {
  ArvGc* genicam = LoadGenicam(kXmlDir + "aravis-synthetic/arv-fake-camera.xml");
  ASSERT_NE(genicam, nullptr);
  auto exposure = ResolveFeature(genicam, GenicamConcept::kExposure, false);
  ASSERT_TRUE(exposure);
  EXPECT_EQ(exposure->name, "ExposureTimeAbs");
  EXPECT_EQ(exposure->type, FeatureType::kFloat);
  EXPECT_DOUBLE_EQ(FeatureToApi(*exposure, 2500.0), 0.0025) << "µs -> s";
  auto gain = ResolveFeature(genicam, GenicamConcept::kGain, false);
  ASSERT_TRUE(gain);
  EXPECT_EQ(gain->name, "GainRaw");
  EXPECT_TRUE(gain->is_raw);
  auto rate = ResolveFeature(genicam, GenicamConcept::kFrameRate, false);
  ASSERT_TRUE(rate);
  EXPECT_EQ(rate->name, "AcquisitionFrameRate");
  EXPECT_FALSE(ResolveFeature(genicam, GenicamConcept::kPtpEnable, false));
  g_object_unref(genicam);
}

TEST(GenicamFeaturesTest, ImperxUsesVendorIntegerExposureAndFramePeriod) {
  ArvGc* genicam = LoadGenicam(kXmlDir + "vendor/Imperx_GEV_B1020C.xml");
  ASSERT_NE(genicam, nullptr);
  auto exposure = ResolveFeature(genicam, GenicamConcept::kExposure, false);
  ASSERT_TRUE(exposure) << "Imperx has no ExposureTime/ExposureTimeAbs";
  EXPECT_EQ(exposure->name, "ExposureTimeRaw");
  EXPECT_EQ(exposure->type, FeatureType::kInteger);
  EXPECT_DOUBLE_EQ(ApiToFeature(*exposure, 0.004), 4000.0) << "s -> µs";
  auto gain = ResolveFeature(genicam, GenicamConcept::kGain, false);
  ASSERT_TRUE(gain);
  EXPECT_EQ(gain->name, "GainRaw");
  auto rate = ResolveFeature(genicam, GenicamConcept::kFrameRate, false);
  ASSERT_TRUE(rate);
  EXPECT_EQ(rate->name, "ProgFrameTimeAbs");
  EXPECT_TRUE(rate->is_period);
  EXPECT_NEAR(ApiToFeature(*rate, 50.0), 20000.0, 1e-9) << "50 Hz = 20000 µs period";
  EXPECT_NEAR(FeatureToApi(*rate, 20000.0), 50.0, 1e-9);
  auto ticks = ResolveFeature(genicam, GenicamConcept::kTickFrequency, false);
  ASSERT_TRUE(ticks);
  EXPECT_EQ(ticks->name, "GevTimestampTickFrequency");
  g_object_unref(genicam);
}

TEST(GenicamFeaturesTest, NullGenicamResolvesNothing) {
  EXPECT_FALSE(ResolveFeature(nullptr, GenicamConcept::kExposure, false));
}

}  // namespace
}  // namespace footscan
