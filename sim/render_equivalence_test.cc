// The packet renderer's paths change no image: a single-ray renderer (SceneTracer::Trace and
// Radiance per sample, the same pixel-centre classification and jittered samples as
// sim/render.cc; render_reference_test_util.h) gives the same noise-free signal and ground
// truth (depth, mask) of the demo scene on every camera of a scaled-down lab rig, bit for bit.
// How the renderer's light and rays compare with the exact path (the calibration models) is
// render_tolerance_test.cc's subject.
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "calib/example_rigs.h"
#include "sim/embree_scene.h"
#include "sim/render.h"
#include "sim/render_demo_scene.h"
#include "sim/render_reference_test_util.h"
#include "sim/render_trace.h"

namespace footscan {
namespace {

using render_reference::ReferencePath;
using render_reference::ReferenceSignal;
using render_reference::ScaledLabRig;

TEST(RenderEquivalenceTest, PacketRendererEqualsTheSingleRayReferenceOnEveryLabCamera) {
  const Rig full = MakeExampleLabRig();
  const Scene scene = MakeRenderDemoScene(full);
  const Rig rig = ScaledLabRig(10);  // 128 x 102 per camera
  RenderOptions options;
  options.keep_signal = true;
  options.seed = 11;
  options.frame_index = 2;
  const FramesetRender frameset = RenderFrameset(scene, rig, options);
  const EmbreeScene embree(scene, &*rig.plate);
  const SceneTracer tracer(scene, embree, &*rig.plate);
  ASSERT_EQ(frameset.cameras.size(), rig.cameras.size());
  size_t pixels = 0, equal = 0, lit = 0, truth_equal = 0, foreground = 0;
  double max_difference = 0.0;
  for (size_t c = 0; c < rig.cameras.size(); ++c) {
    cv::Mat1f depth;
    cv::Mat1b mask;
    const cv::Mat1f reference = ReferenceSignal(tracer, embree, &*rig.plate, rig.cameras[c],
                                                options, ReferencePath::kRendererLight, &depth,
                                                &mask);
    const CameraRender& render = frameset.cameras[c];
    const cv::Mat1f& signal = render.signal_dn;
    for (int y = 0; y < signal.rows; ++y) {
      for (int x = 0; x < signal.cols; ++x) {
        ++pixels;
        const float d = render.depth_m(y, x);
        truth_equal += (std::isnan(depth(y, x)) ? std::isnan(d) : d == depth(y, x)) &&
                       render.mask.Row(y)[x] == mask(y, x);
        foreground += mask(y, x) != 0;
        equal += signal(y, x) == reference(y, x);
        lit += reference(y, x) > 40.0f;
        max_difference = std::max(
            max_difference, static_cast<double>(std::abs(signal(y, x) - reference(y, x))));
      }
    }
  }
  RecordProperty("pixels", static_cast<int>(pixels));
  RecordProperty("bit_identical_pixels", static_cast<int>(equal));
  RecordProperty("max_difference_dn", std::to_string(max_difference));
  // Embree's packet and single-ray traversals agree on these rays, and the packet renderer
  // sums the same terms in the same order: the signal is bit-identical.
  EXPECT_EQ(equal, pixels) << "max difference " << max_difference << " DN";
  // The ground truth (depth, mask) of the tiled pixel-centre pass equals the reference's.
  EXPECT_EQ(truth_equal, pixels);
  EXPECT_GT(foreground, pixels / 20);
  // The frames show the lit foot (not only the dark room).
  EXPECT_GT(lit, pixels / 20);
}

}  // namespace
}  // namespace footscan
