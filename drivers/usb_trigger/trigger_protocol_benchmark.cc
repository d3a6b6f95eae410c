// Throughput of the trigger box protocol code (the host decodes one PULSE_REPORT per trigger
// pulse and one reply per command; at 1 kHz this must stay negligible).
#include "drivers/usb_trigger/box_model.h"
#include "drivers/usb_trigger/protocol.h"

#include <benchmark/benchmark.h>

namespace footscan::usb_trigger {
namespace {

void BM_Crc16_64Bytes(benchmark::State& state) {
  std::vector<uint8_t> bytes(kMaxFrameSize, 0xA5);
  for (auto _ : state) benchmark::DoNotOptimize(Crc16Ccitt(bytes));
  state.SetBytesProcessed(state.iterations() * static_cast<int64_t>(bytes.size()));
}
BENCHMARK(BM_Crc16_64Bytes);

void BM_EncodePulseReport(benchmark::State& state) {
  PulseReport report{123456, 987654321};
  for (auto _ : state) benchmark::DoNotOptimize(EncodeFrame(MakePulseReport(report)));
}
BENCHMARK(BM_EncodePulseReport);

void BM_DecodePulseReport(benchmark::State& state) {
  const std::vector<uint8_t> bytes = *EncodeFrame(MakePulseReport({123456, 987654321}));
  for (auto _ : state) {
    Expected<Frame> frame = DecodeFrame(bytes);
    benchmark::DoNotOptimize(DecodePulseReport(*frame));
  }
}
BENCHMARK(BM_DecodePulseReport);

void BM_DecodeCorruptFrame(benchmark::State& state) {
  std::vector<uint8_t> bytes = *EncodeFrame(MakeStatus(1, BoxStatus{}));
  bytes[10] ^= 0x40;
  for (auto _ : state) benchmark::DoNotOptimize(DecodeFrame(bytes));
}
BENCHMARK(BM_DecodeCorruptFrame);

void BM_BoxModelCommand(benchmark::State& state) {
  TriggerBoxModel box(BoxInfo{0x0100, 1'000'000, 1'000'000'000, 10'000, 8, "BENCH"});
  const std::vector<uint8_t> command = *EncodeFrame(MakeCommand(MessageType::kGetStatus, 1));
  uint64_t now = 0;
  for (auto _ : state) benchmark::DoNotOptimize(box.HandleCommand(command, now += 1000));
}
BENCHMARK(BM_BoxModelCommand);

}  // namespace
}  // namespace footscan::usb_trigger

BENCHMARK_MAIN();
