// Fuzz target: batch plans (pipeline/batch_plan.h, docs/batch.md "Plan file"), parsed from JSON
// text as ReadBatchPlan does. Bad input is a ParseError (a footscan::Error); anything else
// escaping is a finding. A plan that parses must parse again from its ToJson() to the same
// document (fuzz/json_round_trip.h).
#include <cstdint>

#include "fuzz/json_round_trip.h"
#include "pipeline/batch_plan.h"

using namespace footscan;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  return fuzz::JsonRoundTrip(
      data, size, "plan",
      [](const nlohmann::json& doc) { return ParseBatchPlan(doc, "/fuzz/plans/plan.json"); },
      [](const BatchPlan&) {});
}
