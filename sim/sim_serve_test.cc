// `sim serve` end to end: the simulated rig hosted as Aravis fake GigE Vision cameras on
// 127.0.0.2.. (tools/ci/setup-loopback.sh), recorded through the real Aravis backend by the
// capture Recorder with the software trigger; every recorded frame equals the rendered one.
// Two cameras (one above, one below the glass) at 320 x 256, three framesets served twice.
#include "sim/sim_serve.h"

#include <gtest/gtest.h>

#include <cstring>

#include "capture/recorder.h"
#include "capture/session_reader.h"
#include "drivers/aravis/aravis_backend.h"
#include "drivers/camera_manager.h"
#include "core/json_io.h"

namespace footscan {
namespace {

constexpr uint64_t kFrames = 6;

bool SameBytes(const Image& a, const Image& b) {
  if (a.width() != b.width() || a.height() != b.height()) return false;
  for (int y = 0; y < a.height(); ++y) {
    if (std::memcmp(a.Row(y), b.Row(y), static_cast<size_t>(a.width())) != 0) return false;
  }
  return true;
}

TEST(SimServe, AravisRecordingOfServedCamerasEqualsTheRenderedFrames) {
  nlohmann::json doc = ReadJsonFile(std::filesystem::path(FOOTSCAN_SOURCE_DIR) /
                                    "tests/data/sim-scenes/test-small.json");
  doc["motion"]["frames"] = 3;
  const SimScene scene = ParseSimScene(doc, "test-small.json");
  SimServeOptions options;
  options.serial_prefix = "FSSV";
  const SimServer server(scene, options);
  ASSERT_EQ(server.cameras().size(), 2u);
  EXPECT_EQ(server.cameras()[0].address, "127.0.0.2");
  EXPECT_EQ(server.cameras()[1].address, "127.0.0.3");
  ASSERT_EQ(server.num_framesets(), 3);

  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / "footscan_sim_serve_test";
  std::filesystem::remove_all(dir);
  CameraManager manager;
  ASSERT_TRUE(manager.AddBackend(CreateAravisBackend()).ok());
  // The fake camera emits a latched software trigger on its next 25 Hz tick: at 5 Hz no two
  // triggers share a tick unless the machine stalls for 200 ms.
  nlohmann::json config_json = server.CaptureConfigJson((dir / "s").string(), 5.0, kFrames);
  config_json["writer"] = {{"preallocate_bytes", 4 << 20}};
  Expected<CaptureConfig> config = ParseCaptureConfig(config_json, "capture.json", "/");
  ASSERT_TRUE(config) << config.status().ToString();
  Recorder recorder(manager, *config);
  Expected<RecorderSummary> summary = recorder.Run();
  ASSERT_TRUE(summary) << summary.status().ToString();
  EXPECT_EQ(summary->stop_reason, "frame_count") << summary->BriefReport();
  EXPECT_EQ(summary->complete_framesets, kFrames) << summary->BriefReport();

  Expected<SessionReader> reader = SessionReader::Open(dir / "s");
  ASSERT_TRUE(reader) << reader.status().ToString();
  ASSERT_EQ(reader->num_framesets(), kFrames);
  for (size_t i = 0; i < kFrames; ++i) {
    Expected<Frameset> set = reader->ReadFrameset(i);
    ASSERT_TRUE(set) << set.status().ToString();
    ASSERT_EQ(set->frames.size(), 2u);
    const FramesetRender& rendered = server.frameset(static_cast<int>(i % 3));
    for (size_t slot = 0; slot < 2; ++slot) {
      ASSERT_TRUE(set->frames[slot]) << "frameset " << i << " slot " << slot;
      EXPECT_EQ(set->frames[slot]->meta.frame.camera_id, server.cameras()[slot].camera_id);
      EXPECT_TRUE(SameBytes(set->frames[slot]->image, rendered.cameras[slot].image))
          << "frameset " << i << " camera " << server.cameras()[slot].name;
    }
  }
  EXPECT_GE(server.frames_served(0), kFrames);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace footscan
