// Per-frame conversion cost of the V4L2 backend (runs on the acquisition thread, once per
// frame): copies, YUYV conversion and MJPEG decoding at UVC-typical sizes.
#include "drivers/v4l2/v4l2_formats.h"

#include <benchmark/benchmark.h>
#include <linux/videodev2.h>
#include <opencv2/imgcodecs.hpp>

namespace footscan::v4l2 {
namespace {

std::vector<uint8_t> Ramp(int width, int height, int channels) {
  std::vector<uint8_t> bytes(static_cast<size_t>(width) * height * channels);
  for (size_t i = 0; i < bytes.size(); ++i) bytes[i] = static_cast<uint8_t>((i * 7) >> 3);
  return bytes;
}

void Run(benchmark::State& state, uint32_t fourcc, PixelFormat format) {
  const int w = static_cast<int>(state.range(0));
  const int h = static_cast<int>(state.range(1));
  std::vector<uint8_t> input;
  if (fourcc == V4L2_PIX_FMT_MJPEG) {
    const std::vector<uint8_t> grey = Ramp(w, h, 1);
    cv::imencode(".jpg", cv::Mat(h, w, CV_8UC1, const_cast<uint8_t*>(grey.data())), input,
                 {cv::IMWRITE_JPEG_QUALITY, 90});
  } else {
    input = Ramp(w, h, fourcc == V4L2_PIX_FMT_YUYV ? 2 : 1);
  }
  SourceFrame source{fourcc, w, h, fourcc == V4L2_PIX_FMT_MJPEG ? 0u : input.size() / h, input};
  std::vector<uint8_t> out(DeliveredBytes(format, w, h, input.size()));
  for (auto _ : state) {
    Expected<size_t> n = ConvertFrame(source, format, out.data(), out.size());
    if (!n) state.SkipWithError(n.status().message().c_str());
    benchmark::DoNotOptimize(out.data());
  }
  state.counters["fps"] =
      benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}

void BM_GreyToMono8(benchmark::State& s) { Run(s, V4L2_PIX_FMT_GREY, PixelFormat::kMono8); }
void BM_YuyvToMono8(benchmark::State& s) { Run(s, V4L2_PIX_FMT_YUYV, PixelFormat::kMono8); }
void BM_YuyvToBgr8(benchmark::State& s) { Run(s, V4L2_PIX_FMT_YUYV, PixelFormat::kBgr8); }
void BM_MjpegToMono8(benchmark::State& s) { Run(s, V4L2_PIX_FMT_MJPEG, PixelFormat::kMono8); }
void BM_MjpegToBgr8(benchmark::State& s) { Run(s, V4L2_PIX_FMT_MJPEG, PixelFormat::kBgr8); }

void Sizes(benchmark::internal::Benchmark* b) {
  b->Args({640, 480})->Args({1280, 720})->Args({1920, 1080})->Unit(benchmark::kMillisecond);
}
BENCHMARK(BM_GreyToMono8)->Apply(Sizes);
BENCHMARK(BM_YuyvToMono8)->Apply(Sizes);
BENCHMARK(BM_YuyvToBgr8)->Apply(Sizes);
BENCHMARK(BM_MjpegToMono8)->Apply(Sizes);
BENCHMARK(BM_MjpegToBgr8)->Apply(Sizes);

}  // namespace
}  // namespace footscan::v4l2

BENCHMARK_MAIN();
