// Fuzz target: batch plans (pipeline/batch_plan.h, docs/batch.md "Plan file"), parsed from JSON
// text as ReadBatchPlan does. Bad input is a ParseError (a footscan::Error); anything else
// escaping is a finding. A plan that parses must parse again from its ToJson() to the same
// document.
#include <nlohmann/json.hpp>

#include <cstdint>
#include <cstdio>
#include <cstdlib>

#include "core/error.h"
#include "fuzz/fuzz_util.h"
#include "pipeline/batch_plan.h"

using namespace footscan;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  (void)fuzz::ScratchDir();  // silences logging
  const nlohmann::json doc =
      nlohmann::json::parse(data, data + size, nullptr, /*allow_exceptions=*/false);
  if (doc.is_discarded()) return 0;
  const std::filesystem::path file = "/fuzz/plans/plan.json";
  BatchPlan plan;
  try {
    plan = ParseBatchPlan(doc, file);
  } catch (const Error&) {
    return 0;
  }
  try {
    const nlohmann::json written = plan.ToJson();
    const nlohmann::json again = ParseBatchPlan(written, file).ToJson();
    if (again != written) {
      std::fprintf(stderr, "a plan does not parse back to itself:\n%s\n%s\n",
                   written.dump().c_str(), again.dump().c_str());
      std::abort();
    }
  } catch (const Error& e) {
    std::fprintf(stderr, "a plan that parsed does not parse from its ToJson(): %s\n", e.what());
    std::abort();
  }
  return 0;
}
