// Shared helpers of the fuzz targets: most readers take a path, so each run writes its input
// to a file in a per-process scratch folder under $TMPDIR, named with the extension the reader
// dispatches on. libFuzzer often exits without running atexit handlers, so the folder may
// stay: tools/ci/run-fuzzers.sh points TMPDIR into its own scratch folder. Logging is
// silenced so the fuzzer's output stays readable.
#pragma once

#include <unistd.h>

#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <span>
#include <string>

#include "core/logging.h"

namespace footscan::fuzz {

inline const std::filesystem::path& ScratchDir() {
  static const std::filesystem::path dir = [] {
    std::filesystem::path p = std::filesystem::temp_directory_path() /
                              ("footscan-fuzz-" + std::to_string(::getpid()));
    std::filesystem::create_directories(p);
    std::atexit([] {
      std::error_code ec;
      std::filesystem::remove_all(ScratchDir(), ec);
    });
    SetDefaultLogLevel(spdlog::level::off);
    return p;
  }();
  return dir;
}

// Writes `bytes` to `path` (truncating); aborts if the scratch disk refuses, which is not a
// finding of the reader under test.
inline void WriteBytes(const std::filesystem::path& path, std::span<const uint8_t> bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
  out.close();
  if (!out) std::abort();
}

// The input as ScratchDir()/name.
inline std::filesystem::path WriteInput(const uint8_t* data, size_t size, const std::string& name) {
  std::filesystem::path path = ScratchDir() / name;
  WriteBytes(path, std::span<const uint8_t>(data, size));
  return path;
}

}  // namespace footscan::fuzz
