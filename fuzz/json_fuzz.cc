// Fuzz target: JSON files through core/json_io.h: ReadJsonFile, then every JsonReader accessor
// on every member of every object (to a bounded depth), as the format readers use them. Only
// footscan::Error may escape a reader.
#include <cstdint>
#include <string>

#include "core/error.h"
#include "core/json_io.h"
#include "fuzz/fuzz_util.h"

using namespace footscan;

namespace {
template <typename T>
void Try(const JsonReader& reader, const std::string& key) {
  try {
    (void)reader.Get<T>(key);
  } catch (const Error&) {
  }
  try {
    (void)reader.GetOr<T>(key, T{});
  } catch (const Error&) {
  }
}

void Walk(const JsonReader& reader, int depth) {
  if (depth > 8 || !reader.value().is_object()) return;
  try {
    reader.ExpectOnlyKeys({"version", "format", "name"});
  } catch (const Error&) {
  }
  for (const auto& item : reader.value().items()) {
    const std::string& key = item.key();
    (void)reader.Has(key);
    Try<int>(reader, key);
    Try<int64_t>(reader, key);
    Try<uint32_t>(reader, key);
    Try<uint64_t>(reader, key);
    Try<double>(reader, key);
    Try<float>(reader, key);
    Try<bool>(reader, key);
    Try<std::string>(reader, key);
    try {
      (void)reader.Numbers(key);
      (void)reader.Numbers(key, 3);
    } catch (const Error&) {
    }
    try {
      for (const JsonReader& child : reader.Array(key)) Walk(child, depth + 1);
    } catch (const Error&) {
    }
    try {
      Walk(reader.Object(key), depth + 1);
    } catch (const Error&) {
    }
  }
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::filesystem::path path = fuzz::WriteInput(data, size, "input.json");
  nlohmann::json doc;
  try {
    doc = ReadJsonFile(path);
  } catch (const Error&) {
    return 0;
  }
  Walk(JsonReader(doc, path.string()), 0);
  return 0;
}
