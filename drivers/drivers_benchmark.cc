// Per-frame overhead of the camera API: the sim backend (software trigger -> frame delivered ->
// buffer returned) with an empty source and with the test pattern, and the Aravis backend
// streaming free-run from a loopback fake GigE Vision camera (needs tools/ci/setup-loopback.sh). Counters:
// us_per_frame (wall), cpu_us_per_frame (whole process, all threads), copies_per_frame (frames
// whose pixels were not where the source rendered them).
#include <arv.h>
#include <benchmark/benchmark.h>
#include <sys/resource.h>

#include <atomic>
#include <chrono>
#include <cstdio>

#include "drivers/aravis/aravis_backend.h"
#include "drivers/camera_manager.h"

namespace footscan {
namespace {

double ProcessCpuSeconds() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return usage.ru_utime.tv_sec + usage.ru_stime.tv_sec +
         1e-6 * (usage.ru_utime.tv_usec + usage.ru_stime.tv_usec);
}

// Remembers where it rendered the last frame, so the benchmark can count copies.
class RecordingSource final : public SimFrameSource {
 public:
  explicit RecordingSource(bool draw) : draw_(draw), pattern_(CreateTestPatternSource()) {}
  Status Render(const SimFrameRequest& request, const ImageView& out) override {
    last_data_ = out.data();
    return draw_ ? pattern_->Render(request, out) : Status::Ok();
  }
  std::atomic<const uint8_t*> last_data_{nullptr};

 private:
  bool draw_;
  std::shared_ptr<SimFrameSource> pattern_;
};

void RunTriggered(benchmark::State& state, Camera& camera, const RecordingSource* source) {
  const double cpu_start = ProcessCpuSeconds();
  const auto wall_start = std::chrono::steady_clock::now();
  int64_t frames = 0, copies = 0;
  pulse_id_t pulse = 0;
  for (auto _ : state) {
    if (!camera.Trigger(pulse++).ok()) {
      state.SkipWithError("trigger failed");
      break;
    }
    Expected<Frame> frame = camera.WaitFrame(std::chrono::milliseconds(2000));
    if (!frame) {
      state.SkipWithError(frame.status().ToString().c_str());
      break;
    }
    if (source != nullptr && frame->data() != source->last_data_.load()) ++copies;
    ++frames;
  }
  const double wall_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
  const double cpu_s = ProcessCpuSeconds() - cpu_start;
  if (frames > 0) {
    state.counters["us_per_frame"] = 1e6 * wall_s / frames;
    state.counters["cpu_us_per_frame"] = 1e6 * cpu_s / frames;
    if (source != nullptr) state.counters["copies_per_frame"] = double(copies) / frames;
  }
  state.SetItemsProcessed(frames);
}

void BM_SimSoftwareTrigger(benchmark::State& state) {
  auto source = std::make_shared<RecordingSource>(state.range(2) != 0);
  SimCameraSpec spec;
  spec.name = "bench";
  spec.sensor_width = static_cast<int>(state.range(0));
  spec.sensor_height = static_cast<int>(state.range(1));
  spec.source = source;
  DefaultBackendOptions options;
  options.aravis = false;
  options.sim_cameras = {spec};
  CameraManager manager = CameraManager::CreateDefault(options);
  std::shared_ptr<Camera> camera = *manager.OpenCamera("sim:bench");
  CameraConfiguration config;
  config.trigger_mode = TriggerMode::kSoftware;
  (void)camera->Validate(config);
  if (!camera->Configure(config).ok() || !camera->Start().ok()) {
    state.SkipWithError("sim camera did not start");
    return;
  }
  RunTriggered(state, *camera, source.get());
  (void)camera->Stop();
}
// width, height, draw the test pattern (0 = empty source: pure API overhead)
BENCHMARK(BM_SimSoftwareTrigger)->Args({1280, 1024, 0})->Args({1280, 1024, 1})
    ->Args({640, 480, 1})->UseRealTime()->Unit(benchmark::kMicrosecond);

// Free-run at range(2) Hz: wall time per frame is the frame period; cpu_us_per_frame is the
// whole process (the fake camera's sender thread, Aravis' receiver thread and ours).
void BM_AravisLoopbackFreeRun(benchmark::State& state) {
  ArvGvFakeCamera* fake = arv_gv_fake_camera_new_full("127.0.0.2", "BENCH2", nullptr);
  if (!arv_gv_fake_camera_is_running(fake)) {
    g_object_unref(fake);
    state.SkipWithError("no fake camera on 127.0.0.2: run sudo tools/ci/setup-loopback.sh");
    return;
  }
  {
    CameraManager manager;
    (void)manager.AddBackend(CreateAravisBackend());
    Expected<std::shared_ptr<Camera>> camera = manager.OpenCamera("aravis:127.0.0.2");
    CameraConfiguration config;
    config.trigger_mode = TriggerMode::kFreeRun;
    config.frame_rate_hz = static_cast<double>(state.range(2));
    config.roi = Roi{0, 0, static_cast<int>(state.range(0)), static_cast<int>(state.range(1))};
    config.exposure_s = 1e-4;
    config.buffer_count = 16;
    if (camera) (void)(*camera)->Validate(config);
    if (!camera || !(*camera)->Configure(config).ok() || !(*camera)->Start().ok()) {
      state.SkipWithError("fake camera did not start");
    } else {
      const double cpu_start = ProcessCpuSeconds();
      const auto wall_start = std::chrono::steady_clock::now();
      int64_t frames = 0;
      for (auto _ : state) {
        Expected<Frame> frame = (*camera)->WaitFrame(std::chrono::milliseconds(2000));
        if (!frame) {
          state.SkipWithError(frame.status().ToString().c_str());
          break;
        }
        ++frames;
      }
      const double wall_s =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
      CameraStatistics stats = (*camera)->Statistics();
      if (frames > 0) {
        state.counters["us_per_frame"] = 1e6 * wall_s / frames;
        state.counters["cpu_us_per_frame"] = 1e6 * (ProcessCpuSeconds() - cpu_start) / frames;
      }
      state.counters["incomplete"] = static_cast<double>(stats.frames_incomplete);
      state.counters["dropped"] = static_cast<double>(stats.frames_dropped);
      state.SetItemsProcessed(frames);
      (void)(*camera)->Stop();
    }
  }
  g_object_unref(fake);
}
// width, height, frame rate (Hz)
BENCHMARK(BM_AravisLoopbackFreeRun)->Args({512, 512, 100})->Args({1280, 1024, 100})
    ->UseRealTime()->Unit(benchmark::kMicrosecond)->MinTime(2.0);

}  // namespace
}  // namespace footscan

BENCHMARK_MAIN();
