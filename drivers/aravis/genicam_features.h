// GenICam feature names differ between SFNC versions and vendors: exposure is ExposureTime
// (SFNC 2), ExposureTimeAbs (SFNC 1 / GigE Vision era), or a vendor integer such as Imperx's
// ExposureTimeRaw in microseconds. This file resolves each concept the backend needs to the
// first candidate a camera description implements, with its type and its unit, so that the
// rest of the backend speaks seconds, dB and Hz. Candidates are tried in order.
#pragma once

#include <arv.h>

#include <optional>
#include <string>
#include <string_view>

namespace footscan {

enum class GenicamConcept {
  kExposure,        // API unit: seconds
  kGain,            // API unit: dB (raw gains are written 1:1, in the vendor's units)
  kFrameRate,       // API unit: Hz
  kFrameRateEnable, // Boolean that must be true for the frame rate to apply
  kPtpEnable,       // Boolean: IEEE 1588 on
  kPtpStatus,       // Enumeration: Master / Slave / ...
  kTickFrequency,   // Integer: device timestamp ticks per second
};

enum class FeatureType { kFloat, kInteger, kBoolean, kEnumeration };

struct ResolvedFeature {
  std::string name;        // the GenICam feature name
  FeatureType type = FeatureType::kFloat;
  double api_per_unit = 1.0;  // API value = feature value * api_per_unit (1e-6 for µs)
  bool is_period = false;     // the feature is a period (1 / API value), e.g. ProgFrameTimeAbs
  bool is_raw = false;        // vendor units, not the API unit (GainRaw)
};

// The first candidate of `what` that `genicam` defines with the expected node type; when
// `check_available` is set, it must also be available now (pIsAvailable evaluates true, which
// reads the device). nullopt if none.
std::optional<ResolvedFeature> ResolveFeature(ArvGc* genicam, GenicamConcept what,
                                              bool check_available);

// Feature value in API units <-> feature units.
double FeatureToApi(const ResolvedFeature& feature, double feature_value);
double ApiToFeature(const ResolvedFeature& feature, double api_value);

}  // namespace footscan
