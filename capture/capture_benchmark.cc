// Capture throughput on this machine's disk (docs/performance.md, "Capture performance"):
//   BM_RawDirectWrite        sequential O_DIRECT writes of 8 MiB blocks, then fdatasync
//                            (dd bs=8M oflag=direct conv=fdatasync): the disk's raw rate.
//   BM_SessionWriterFlatOut  12 camera streams of 1280x1024 8-bit records written as fast as
//                            they go from 12 threads (CRC-32C, headers, fallocate, O_DIRECT,
//                            fdatasync).
//   BM_Recorder12Cameras/F   the whole recorder: 12 sim cameras, 1280x1024 Mono8, F fps,
//                            software trigger, for FOOTSCAN_BENCH_SECONDS (default 20) s, with
//                            the raw rate measured right before and right after on the same
//                            disk (2 GiB each); reports written MB/s, raw MB/s, their ratio,
//                            drops and CPU per frame (whole process).
//   BM_Recorder12CamerasOneWriter/F   the same with one writer thread instead of two.
//   BM_Recorder12CamerasInlineSync/F  one writer thread, periodic fdatasync in it
//                            (SegmentWriterOptions::background_sync = false): the old writer.
// Files go to FOOTSCAN_BENCH_DIR (default: the current folder) and are deleted afterwards.
#include <benchmark/benchmark.h>
#include <fcntl.h>
#include <time.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <thread>

#include "capture/recorder.h"
#include "capture/session_writer.h"
#include "drivers/sim/sim_backend.h"

namespace footscan {
namespace {

constexpr int kWidth = 1280;
constexpr int kHeight = 1024;
constexpr int kCameras = 12;

std::filesystem::path BenchDir(const std::string& name) {
  const char* env = std::getenv("FOOTSCAN_BENCH_DIR");
  auto dir = std::filesystem::path(env != nullptr ? env : ".") / ("footscan_bench_" + name);
  std::filesystem::remove_all(dir);
  return dir;
}

double BenchSeconds() {
  const char* env = std::getenv("FOOTSCAN_BENCH_SECONDS");
  return env != nullptr ? std::atof(env) : 20.0;
}

double CpuSeconds() {
  timespec ts{};
  ::clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + static_cast<double>(ts.tv_nsec) * 1e-9;
}

// The disk's raw sequential rate: `total` bytes of 8 MiB O_DIRECT pwrites to a new file, then
// fdatasync (what `dd if=/dev/zero bs=8M oflag=direct conv=fdatasync` does). MB/s, or -1.
double RawDirectRate(const std::filesystem::path& dir, uint64_t total) {
  std::filesystem::create_directories(dir);
  const size_t block = 8 << 20;
  RecordBuffer buffer(block);
  std::memset(buffer.data(), 0x5A, block);
  const auto file = dir / "raw.bin";
  const int fd = ::open(file.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_DIRECT, 0644);
  if (fd < 0) return -1.0;
  const auto start = std::chrono::steady_clock::now();
  bool ok = true;
  for (uint64_t done = 0; ok && done < total; done += block) {
    ok = ::pwrite(fd, buffer.data(), block, static_cast<off_t>(done)) == static_cast<ssize_t>(block);
  }
  ok = ok && ::fdatasync(fd) == 0;
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  ::close(fd);
  std::filesystem::remove(file);
  return ok ? static_cast<double>(total) / s / 1e6 : -1.0;
}

void BM_RawDirectWrite(benchmark::State& state) {
  const auto dir = BenchDir("raw");
  const uint64_t total = static_cast<uint64_t>(state.range(0)) << 20;
  for (auto _ : state) {
    const auto start = std::chrono::steady_clock::now();
    const double rate = RawDirectRate(dir, total);
    if (rate < 0) {
      state.SkipWithError("O_DIRECT write failed");
      break;
    }
    state.SetIterationTime(std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
    state.counters["MB_per_s"] = rate;
  }
  state.SetBytesProcessed(static_cast<int64_t>(total) * state.iterations());
  std::filesystem::remove_all(dir);
}
BENCHMARK(BM_RawDirectWrite)->Arg(4096)->Iterations(1)->UseManualTime()->Unit(benchmark::kSecond);

void BM_SessionWriterFlatOut(benchmark::State& state) {
  const auto dir = BenchDir("flat");
  const uint64_t total = static_cast<uint64_t>(state.range(0)) << 20;
  const size_t payload = static_cast<size_t>(kWidth) * kHeight;
  const uint64_t frames_per_camera = total / kCameras / payload;
  for (auto _ : state) {
    std::vector<SessionCamera> cameras;
    for (int i = 0; i < kCameras; ++i) cameras.push_back({static_cast<camera_id_t>(i), "cam" + std::to_string(i), "", ""});
    auto writer = SessionWriter::Create(dir, cameras, SessionWriterOptions());
    if (!writer) {
      state.SkipWithError(writer.status().ToString().c_str());
      break;
    }
    const double cpu0 = CpuSeconds();
    const auto start = std::chrono::steady_clock::now();
    std::vector<std::thread> threads;
    for (int i = 0; i < kCameras; ++i) {
      threads.emplace_back([&, i] {
        RecordBuffer buffer(payload);
        std::memset(buffer.payload(), i, payload);
        RecordMeta meta;
        meta.frame.camera_id = static_cast<camera_id_t>(i);
        meta.frame.width = kWidth;
        meta.frame.height = kHeight;
        meta.frame.stride_bytes = kWidth;
        meta.frame.bytes_used = payload;
        for (uint64_t f = 0; f < frames_per_camera; ++f) {
          meta.frame.sequence = f;
          meta.frame.pulse_id = f;
          if (!(*writer)->stream(i).Write(meta, buffer).ok()) return;
        }
      });
    }
    for (auto& t : threads) t.join();
    auto manifest = (*writer)->Finalize(FinalizeInput{});
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    state.SetIterationTime(s);
    const double frames = static_cast<double>(frames_per_camera * kCameras);
    state.counters["MB_per_s"] = frames * static_cast<double>(RecordSizeFor(payload)) / s / 1e6;
    state.counters["cpu_ms_per_frame"] = (CpuSeconds() - cpu0) * 1e3 / frames;
    state.counters["direct_io"] = (*writer)->stream(0).direct_io_active() ? 1 : 0;
  }
  std::filesystem::remove_all(dir);
}
BENCHMARK(BM_SessionWriterFlatOut)->Arg(8192)->Iterations(1)->UseManualTime()->Unit(benchmark::kSecond);

// A frame source that costs almost nothing, so the benchmark measures the recorder, not the
// renderer: it stamps the sequence into the first row and leaves the rest of the buffer as is.
class StampSource : public SimFrameSource {
 public:
  Status Render(const SimFrameRequest& request, const ImageView& out) override {
    std::memcpy(out.Row(0), &request.sequence, sizeof(request.sequence));
    return Status::Ok();
  }
};

void RunRecorder12Cameras(benchmark::State& state, bool background_sync, size_t writers) {
  const auto dir = BenchDir("recorder");
  const double seconds = BenchSeconds();
  const auto fps = static_cast<double>(state.range(0));
  const uint64_t raw_bytes = 2048ull << 20;
  for (auto _ : state) {
    const double raw_before = RawDirectRate(BenchDir("raw"), raw_bytes);
    DefaultBackendOptions backends;
    backends.aravis = false;
    auto source = std::make_shared<StampSource>();
    CaptureConfig config;
    config.output = dir;
    config.frame_rate_hz = fps;
    config.duration_s = seconds;
    config.trigger_uri = "software:";
    config.trigger.rate_hz = fps;
    config.queue_frames = 48;  // 0.8 s of frames per camera at 60 fps (755 MB in all)
    config.writer.background_sync = background_sync;
    for (int i = 0; i < kCameras; ++i) {
      SimCameraSpec spec;
      spec.name = "cam" + std::to_string(i);
      spec.source = source;
      backends.sim_cameras.push_back(spec);
      CaptureCamera camera;
      camera.name = spec.name;
      camera.uri = "sim:" + spec.name;
      camera.config.camera_id = static_cast<camera_id_t>(i);
      camera.config.exposure_s = 0.001;
      camera.config.frame_rate_hz = fps;
      camera.config.trigger_mode = TriggerMode::kSoftware;
      camera.config.buffer_count = 16;
      config.cameras.push_back(camera);
    }
    CameraManager manager = CameraManager::CreateDefault(backends);
    Recorder recorder(manager, config);
    recorder.SetWriterThreads(writers);
    Expected<RecorderSummary> summary = recorder.Run();
    if (!summary) {
      state.SkipWithError(summary.status().ToString().c_str());
      break;
    }
    uint64_t frames = 0, drops = 0;
    for (const auto& c : summary->cameras) {
      frames += c.frames;
      drops += c.queue_drops + c.camera_drops;
    }
    state.SetIterationTime(summary->duration_s);
    std::filesystem::remove_all(dir);
    const double raw_after = RawDirectRate(BenchDir("raw"), raw_bytes);
    const double raw = 0.5 * (raw_before + raw_after);
    const double written = static_cast<double>(summary->bytes_written) / summary->duration_s / 1e6;
    const double offered = kCameras * fps * static_cast<double>(RecordSizeFor(kWidth * kHeight)) / 1e6;
    state.counters["MB_per_s"] = written;
    state.counters["offered_MB_per_s"] = offered;
    // The disk's raw rate in the same run: 2 GiB of 8 MiB O_DIRECT writes before and after.
    state.counters["raw_MB_per_s"] = raw;
    state.counters["raw_before"] = raw_before;
    state.counters["raw_after"] = raw_after;
    // Written / raw; and written / what could be written (the offered rate if the disk is
    // faster, the raw rate if not).
    state.counters["ratio_raw"] = written / raw;
    state.counters["ratio_achievable"] = written / std::min(raw, offered);
    state.counters["frames"] = static_cast<double>(frames);
    state.counters["drops"] = static_cast<double>(drops);
    state.counters["complete_framesets"] = static_cast<double>(summary->complete_framesets);
    state.counters["framesets"] = static_cast<double>(summary->framesets);
    state.counters["cpu_ms_per_frame"] = summary->cpu_s * 1e3 / static_cast<double>(std::max<uint64_t>(frames, 1));
  }
  std::filesystem::remove_all(dir);
}
void BM_Recorder12Cameras(benchmark::State& state) {
  RunRecorder12Cameras(state, true, Recorder::kDefaultWriterThreads);
}
BENCHMARK(BM_Recorder12Cameras)->Arg(60)->Arg(30)->Iterations(1)->UseManualTime()->Unit(benchmark::kSecond);

// The same with one writer thread, and with one writer thread whose periodic fdatasyncs are
// inline (the writer before 2026-12-13), to compare them in one run.
void BM_Recorder12CamerasOneWriter(benchmark::State& state) { RunRecorder12Cameras(state, true, 1); }
BENCHMARK(BM_Recorder12CamerasOneWriter)->Arg(60)->Arg(30)->Iterations(1)->UseManualTime()->Unit(benchmark::kSecond);
void BM_Recorder12CamerasInlineSync(benchmark::State& state) { RunRecorder12Cameras(state, false, 1); }
BENCHMARK(BM_Recorder12CamerasInlineSync)->Arg(60)->Iterations(1)->UseManualTime()->Unit(benchmark::kSecond);

}  // namespace
}  // namespace footscan

BENCHMARK_MAIN();
