// The harness shared by the fuzz targets of JSON readers whose value writes itself back as
// JSON (batch plans, simulation scenes): the input is parsed as JSON text (not JSON: nothing
// to test), then by the reader; a footscan::Error there is the reader refusing bad input, as it
// should. A value that is read must pass `check` and read again from its ToJson() to the same
// document; anything else (another exception, a Check() or re-read that throws, a document
// that changes) aborts with a message saying which, so libFuzzer keeps the input.
#pragma once

#include <nlohmann/json.hpp>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string_view>

#include "core/error.h"
#include "fuzz/fuzz_util.h"

namespace footscan::fuzz {

// `read(doc)` returns the reader's value (throws footscan::Error on bad input); `check(value)`
// holds the properties a read value must have (throws footscan::Error when one fails). `what`
// names the value in the messages ("plan", "scene").
template <typename Read, typename Check>
int JsonRoundTrip(const uint8_t* data, size_t size, std::string_view what, Read read,
                  Check check) {
  (void)ScratchDir();  // silences logging
  const nlohmann::json doc =
      nlohmann::json::parse(data, data + size, nullptr, /*allow_exceptions=*/false);
  if (doc.is_discarded()) return 0;
  decltype(read(doc)) value;
  try {
    value = read(doc);
  } catch (const Error&) {
    return 0;
  }
  try {
    check(value);
    const nlohmann::json written = value.ToJson();
    const nlohmann::json again = read(written).ToJson();
    if (again != written) {
      std::fprintf(stderr, "a %.*s does not read back to itself from its ToJson():\n%s\n%s\n",
                   static_cast<int>(what.size()), what.data(), written.dump().c_str(),
                   again.dump().c_str());
      std::abort();
    }
  } catch (const Error& e) {
    std::fprintf(stderr, "a %.*s that was read fails its check or does not read back: %s\n",
                 static_cast<int>(what.size()), what.data(), e.what());
    std::abort();
  }
  return 0;
}

}  // namespace footscan::fuzz
