// The depth stage on a simulated lab-rig frameset (the renderer's demo foot, flattened onto
// the glass): accuracy against the renderer's ground-truth depth, the sole on the glass seen
// from below with and without the refraction model, multi-view consistency, and bad input.
#include "recon/depth_stage.h"

#include <gtest/gtest.h>

#include <cstdio>

#include "core/error.h"
#include "recon/depth_stage_test_util.h"

namespace footscan {
namespace {

using depth_test::CompareWithTruth;
using depth_test::RenderedFrameset;

// Pods above-0 (cameras 1, 2), above-1 (3, 4) and below-heel (9, 10).
const RenderedFrameset& Frameset() {
  static const RenderedFrameset frameset = depth_test::RenderLab({1, 2, 3, 4, 9, 10});
  return frameset;
}

const DepthStageResult& StageResult() {
  static const DepthStageResult result =
      DepthStage(Frameset().rig, DepthStageOptions{}).Run(Frameset().images, Frameset().masks);
  return result;
}

const DepthMap& MapOf(const DepthStageResult& result, const std::string& pod) {
  for (const DepthMap& map : result.depth_maps) {
    if (map.pod == pod) return map;
  }
  throw NotFound(pod);
}

TEST(DepthStageTest, PodsMatchGroundTruthDepth) {
  const DepthStageResult& result = StageResult();
  ASSERT_EQ(result.depth_maps.size(), 3u);
  std::printf("%s", result.summary.FullReport().c_str());
  for (const DepthMap& map : result.depth_maps) {
    const CameraRender& truth = Frameset().Camera(map.camera_id);
    const depth_test::DepthErrors errors = CompareWithTruth(map, truth);
    // Density: samples per foreground pixel of the reference camera whose true point the other
    // camera sees too (where stereo is possible at all), and per foreground pixel.
    const size_t stereo_pixels = depth_test::StereoVisiblePixels(Frameset(), map);
    const double density = static_cast<double>(map.samples.size()) / stereo_pixels;
    std::printf("%s: %zu foreground px, %zu seen by both cameras, %.3f of all foreground\n",
                map.pod.c_str(), depth_test::MaskPixels(truth), stereo_pixels,
                static_cast<double>(map.samples.size()) / depth_test::MaskPixels(truth));
    std::printf("%s: %zu samples, density %.3f of the mask, compared %zu: median %.3f mm, "
                "p95 %.3f mm\n", map.pod.c_str(), map.samples.size(), density, errors.compared,
                1e3 * errors.Percentile(0.5), 1e3 * errors.Percentile(0.95));
    EXPECT_GT(errors.compared, map.samples.size() * 8 / 10) << map.pod;
    EXPECT_LT(errors.Percentile(0.5), 0.0003) << map.pod;
    EXPECT_LT(errors.Percentile(0.95), 0.0015) << map.pod;
    EXPECT_GT(density, 0.7) << map.pod;
    size_t with_normal = 0;
    for (const DepthSample& sample : map.samples) {
      ASSERT_NEAR(sample.ray_direction.norm(), 1.0f, 1e-5f);
      const Eigen::Vector3f along = sample.point_in_world - sample.ray_origin_in_world;
      ASSERT_GT(along.dot(sample.ray_direction), 0.0f);
      ASSERT_LT((along - along.dot(sample.ray_direction) * sample.ray_direction).norm(), 1e-6f);
      if (sample.normal_in_world.squaredNorm() > 0.0f) {
        ++with_normal;
        ASSERT_LT(sample.normal_in_world.dot(sample.ray_direction), 0.0f);
      }
    }
    EXPECT_GT(with_normal, map.samples.size() * 7 / 10) << map.pod;
  }
}

// Heights of the samples whose true surface point lies on the glass (z < 0.05 mm): the true
// point is the sample's exact ray at the renderer's depth.
std::vector<double> ContactHeights(const DepthMap& map, const DepthMap& exact_map,
                                   const CameraRender& truth) {
  cv::Mat1b contact(map.height, map.width, uint8_t{0});
  for (const DepthSample& sample : exact_map.samples) {
    const std::optional<double> depth = depth_test::TrueDepth(truth, sample.pixel);
    if (!depth) continue;
    const double z = sample.ray_origin_in_world.z() + *depth * sample.ray_direction.z();
    if (z < 5e-5) contact(static_cast<int>(std::lround(sample.pixel.y())),
                          static_cast<int>(std::lround(sample.pixel.x()))) = 255;
  }
  std::vector<double> heights;
  for (const DepthSample& sample : map.samples) {
    if (contact(static_cast<int>(std::lround(sample.pixel.y())),
                static_cast<int>(std::lround(sample.pixel.x())))) {
      heights.push_back(std::abs(static_cast<double>(sample.point_in_world.z())));
    }
  }
  std::sort(heights.begin(), heights.end());
  return heights;
}

TEST(DepthStageTest, SoleOnGlassExactOnlyWithRefraction) {
  const RenderedFrameset& frameset = Frameset();
  const Rig below = depth_test::SubRig(frameset.rig, {9, 10});
  const CameraImages images = {{9, frameset.images.at(9)}, {10, frameset.images.at(10)}};
  const CameraImages masks = {{9, frameset.masks.at(9)}, {10, frameset.masks.at(10)}};
  DepthStageOptions options;
  options.check_consistency = false;
  options.stereo.clamp_to_glass = false;  // the raw triangulation, noise below the glass kept
  const DepthStageResult exact = DepthStage(below, options).Run(images, masks);
  options.rectification.refraction = false;
  const DepthStageResult pinhole = DepthStage(below, options).Run(images, masks);
  const CameraRender& truth = frameset.Camera(9);
  const std::vector<double> exact_z =
      ContactHeights(exact.depth_maps[0], exact.depth_maps[0], truth);
  const std::vector<double> pinhole_z =
      ContactHeights(pinhole.depth_maps[0], exact.depth_maps[0], truth);
  ASSERT_GT(exact_z.size(), 10000u);
  ASSERT_GT(pinhole_z.size(), 10000u);
  const auto at = [](const std::vector<double>& v, double p) {
    return v[static_cast<size_t>(p * (v.size() - 1))];
  };
  std::printf("contact samples: exact %zu, |z| median %.3f mm, p90 %.3f mm; refraction ignored "
              "%zu, |z| median %.3f mm, p10 %.3f mm\n", exact_z.size(), 1e3 * at(exact_z, 0.5),
              1e3 * at(exact_z, 0.9), pinhole_z.size(), 1e3 * at(pinhole_z, 0.5),
              1e3 * at(pinhole_z, 0.1));
  EXPECT_LT(at(exact_z, 0.5), 0.0002);
  EXPECT_LT(at(exact_z, 0.9), 0.0005);
  EXPECT_GT(at(pinhole_z, 0.5), 0.002);
  EXPECT_GT(at(pinhole_z, 0.1), 0.001);
}

TEST(DepthStageTest, ConsistencyDropsInjectedOutliers) {
  DepthStageOptions options;
  options.check_consistency = false;
  DepthStageResult result =
      DepthStage(Frameset().rig, options).Run(Frameset().images, Frameset().masks);
  // Pull every 10th sample of pod above-0 2 cm towards its camera: free space for the others.
  std::vector<DepthMap> maps = result.depth_maps;
  DepthMap* above0 = nullptr;
  for (DepthMap& map : maps) above0 = map.pod == "above-0" ? &map : above0;
  ASSERT_NE(above0, nullptr);
  std::vector<Eigen::Vector3f> outliers;
  for (size_t s = 0; s < above0->samples.size(); s += 10) {
    DepthSample& sample = above0->samples[s];
    sample.point_in_world -= 0.02f * sample.ray_direction;
    outliers.push_back(sample.point_in_world);
  }
  const size_t before = above0->samples.size();
  const DepthConsistencySummary summary =
      FilterConsistentDepth(Frameset().rig, maps, DepthConsistencyOptions{});
  std::printf("consistency: %s\n", summary.BriefReport().c_str());
  size_t outliers_left = 0;
  for (const DepthSample& sample : above0->samples) {
    for (const Eigen::Vector3f& outlier : outliers) {
      if ((sample.point_in_world - outlier).squaredNorm() == 0.0f) ++outliers_left;
    }
    if (outliers_left > outliers.size()) break;
  }
  const size_t inliers = before - outliers.size();
  const size_t inliers_kept = above0->samples.size() - outliers_left;
  std::printf("above-0: %zu of %zu outliers left, %zu of %zu inliers kept\n", outliers_left,
              outliers.size(), inliers_kept, inliers);
  EXPECT_EQ(summary.input_samples, summary.kept_samples + summary.dropped_disagreeing +
                                       summary.dropped_unjudged);
  // Outliers that another pod sees are dropped; those seen by no other pod cannot be judged
  // (about 60 % of above-0's samples since the rectified views keep the whole overlap: the
  // edge of its view is seen by no other rendered pod).
  EXPECT_LT(outliers_left, outliers.size() * 65 / 100);
  EXPECT_GT(inliers_kept, inliers * 9 / 10);
}

TEST(DepthStageTest, BadInputGivesClearErrors) {
  const RenderedFrameset& frameset = Frameset();
  // A pod with one camera.
  try {
    DepthStage(depth_test::SubRig(frameset.rig, {1, 2, 9}), DepthStageOptions{});
    ADD_FAILURE() << "a one-camera pod was accepted";
  } catch (const InvalidArgument& error) {
    EXPECT_NE(std::string(error.what()).find("pod 'below-heel' has 1 camera(s) (9)"),
              std::string::npos) << error.what();
  }
  const DepthStage stage(depth_test::SubRig(frameset.rig, {1, 2}), DepthStageOptions{});
  // The only pod has a camera without an image: nothing to compute.
  CameraImages images = {{1, frameset.images.at(1)}};
  EXPECT_THROW(stage.Run(images), NotFound);
  // An image of a camera the rig does not have.
  images = {{1, frameset.images.at(1)}, {2, frameset.images.at(2)}, {9, frameset.images.at(9)}};
  try {
    stage.Run(images);
    ADD_FAILURE() << "an image of an unknown camera was accepted";
  } catch (const InvalidArgument& error) {
    EXPECT_NE(std::string(error.what()).find("camera 9, which rig"), std::string::npos);
  }
  images.erase(9);
  // Empty masks everywhere: the foot is not in view.
  Image empty(ImageFormat{1280, 1024, 1, SampleType::kU8});
  ToCvMat(empty).setTo(0);
  EXPECT_THROW(stage.Run(images, {{1, empty.view()}, {2, empty.view()}}), FailedPrecondition);
  // A mask of the wrong size.
  Image small(ImageFormat{64, 64, 1, SampleType::kU8});
  EXPECT_THROW(stage.Run(images, {{1, small.view()}}), InvalidArgument);
  // Bad options name the field.
  DepthStageOptions options;
  options.stereo.match.block_size = 4;
  try {
    DepthStage(depth_test::SubRig(frameset.rig, {1, 2}), options);
    ADD_FAILURE() << "an even block size was accepted";
  } catch (const InvalidArgument& error) {
    EXPECT_STREQ(error.what(), "StereoMatchOptions::block_size = 4: must be odd");
  }
}

TEST(DepthStageTest, EmptyMaskOfOnePodGivesAnEmptyMapWithANote) {
  const RenderedFrameset& frameset = Frameset();
  const Rig rig = depth_test::SubRig(frameset.rig, {1, 2, 9, 10});
  Image empty(ImageFormat{1280, 1024, 1, SampleType::kU8});
  ToCvMat(empty).setTo(0);
  CameraImages masks = frameset.masks;
  masks[9] = empty.view();
  masks.erase(3);
  masks.erase(4);
  CameraImages images = frameset.images;
  images.erase(3);
  images.erase(4);
  DepthStageOptions options;
  options.check_consistency = false;
  const DepthStageResult result = DepthStage(rig, options).Run(images, masks);
  ASSERT_EQ(result.depth_maps.size(), 2u);
  EXPECT_GT(MapOf(result, "above-0").samples.size(), 10000u);
  EXPECT_TRUE(MapOf(result, "below-heel").samples.empty());
  EXPECT_EQ(result.summary.pods[1].note, "empty mask: no foreground in the reference camera");
}

// A dropped frame (one pod camera without an image) skips that pod with a note; the other
// pod is still computed.
TEST(DepthStageTest, PodWithAMissingImageIsSkippedWithANote) {
  const RenderedFrameset& frameset = Frameset();
  const Rig rig = depth_test::SubRig(frameset.rig, {1, 2, 9, 10});
  CameraImages images = frameset.images;
  CameraImages masks = frameset.masks;
  for (camera_id_t id : {3, 4, 10}) {
    images.erase(id);
    masks.erase(id);
  }
  DepthStageOptions options;
  options.check_consistency = false;
  const DepthStageResult result = DepthStage(rig, options).Run(images, masks);
  ASSERT_EQ(result.depth_maps.size(), 2u);
  EXPECT_GT(MapOf(result, "above-0").samples.size(), 10000u);
  EXPECT_TRUE(MapOf(result, "below-heel").samples.empty());
  EXPECT_EQ(MapOf(result, "below-heel").camera_id, 9u);
  EXPECT_EQ(result.summary.pods[1].note, "no image for camera 10 ('" + rig.Camera(10).name +
                                             "'): pod skipped");
  EXPECT_EQ(result.summary.samples, MapOf(result, "above-0").samples.size());
}

}  // namespace
}  // namespace footscan
