#include "drivers/aravis/genicam_features.h"

#include <array>
#include <vector>

namespace footscan {
namespace {

struct Candidate {
  const char* name;
  FeatureType type;
  double api_per_unit;
  bool is_period;
  bool is_raw;
};

// Candidate lists, most standard first. Units: SFNC exposure features are in µs.
const std::vector<Candidate>& Candidates(GenicamConcept what) {
  static const std::vector<Candidate> kExposure = {
      {"ExposureTime", FeatureType::kFloat, 1e-6, false, false},
      {"ExposureTimeAbs", FeatureType::kFloat, 1e-6, false, false},
      {"ExposureTimeRaw", FeatureType::kInteger, 1e-6, false, false},  // Imperx, Basler: µs
      {"ExposureTimeAbs", FeatureType::kInteger, 1e-6, false, false},
      {"Shutter", FeatureType::kInteger, 1e-6, false, false},          // some older models
  };
  static const std::vector<Candidate> kGain = {
      {"Gain", FeatureType::kFloat, 1.0, false, false},
      {"GainAbs", FeatureType::kFloat, 1.0, false, false},
      {"GainRaw", FeatureType::kInteger, 1.0, false, true},
      {"AnalogGain", FeatureType::kInteger, 1.0, false, true},          // Imperx
      {"AnalogGain", FeatureType::kFloat, 1.0, false, true},
  };
  static const std::vector<Candidate> kFrameRate = {
      {"AcquisitionFrameRate", FeatureType::kFloat, 1.0, false, false},
      {"AcquisitionFrameRateAbs", FeatureType::kFloat, 1.0, false, false},
      {"AcquisitionFrameRate", FeatureType::kInteger, 1.0, false, false},
      {"ProgFrameTimeAbs", FeatureType::kInteger, 1e-6, true, false},   // Imperx: period in µs
  };
  static const std::vector<Candidate> kFrameRateEnable = {
      {"AcquisitionFrameRateEnable", FeatureType::kBoolean, 1.0, false, false},
      {"AcquisitionFrameRateEnabled", FeatureType::kBoolean, 1.0, false, false},
      {"ProgFrameTimeEnable", FeatureType::kBoolean, 1.0, false, false},
  };
  static const std::vector<Candidate> kPtpEnable = {
      {"PtpEnable", FeatureType::kBoolean, 1.0, false, false},
      {"GevIEEE1588", FeatureType::kBoolean, 1.0, false, false},
  };
  static const std::vector<Candidate> kPtpStatus = {
      {"PtpStatus", FeatureType::kEnumeration, 1.0, false, false},
      {"GevIEEE1588Status", FeatureType::kEnumeration, 1.0, false, false},
  };
  static const std::vector<Candidate> kTickFrequency = {
      {"GevTimestampTickFrequency", FeatureType::kInteger, 1.0, false, false},
      {"TimestampTickFrequency", FeatureType::kInteger, 1.0, false, false},
  };
  switch (what) {
    case GenicamConcept::kExposure: return kExposure;
    case GenicamConcept::kGain: return kGain;
    case GenicamConcept::kFrameRate: return kFrameRate;
    case GenicamConcept::kFrameRateEnable: return kFrameRateEnable;
    case GenicamConcept::kPtpEnable: return kPtpEnable;
    case GenicamConcept::kPtpStatus: return kPtpStatus;
    case GenicamConcept::kTickFrequency: return kTickFrequency;
  }
  return kExposure;
}

bool HasType(ArvGcNode* node, FeatureType type) {
  switch (type) {
    case FeatureType::kFloat: return ARV_IS_GC_FLOAT(node);
    case FeatureType::kInteger: return ARV_IS_GC_INTEGER(node) && !ARV_IS_GC_ENUMERATION(node);
    case FeatureType::kBoolean: return ARV_IS_GC_BOOLEAN(node);
    case FeatureType::kEnumeration: return ARV_IS_GC_ENUMERATION(node);
  }
  return false;
}

}  // namespace

std::optional<ResolvedFeature> ResolveFeature(ArvGc* genicam, GenicamConcept what,
                                              bool check_available) {
  if (genicam == nullptr) return std::nullopt;
  for (const Candidate& candidate : Candidates(what)) {
    ArvGcNode* node = arv_gc_get_node(genicam, candidate.name);
    if (node == nullptr || !ARV_IS_GC_FEATURE_NODE(node) || !HasType(node, candidate.type)) {
      continue;
    }
    if (check_available) {
      GError* error = nullptr;
      gboolean available = arv_gc_feature_node_is_available(ARV_GC_FEATURE_NODE(node), &error);
      if (error != nullptr) {
        g_clear_error(&error);
        continue;
      }
      if (!available) continue;
    }
    return ResolvedFeature{candidate.name, candidate.type, candidate.api_per_unit,
                           candidate.is_period, candidate.is_raw};
  }
  return std::nullopt;
}

double FeatureToApi(const ResolvedFeature& feature, double feature_value) {
  double value = feature_value * feature.api_per_unit;
  return feature.is_period ? (value > 0.0 ? 1.0 / value : 0.0) : value;
}

double ApiToFeature(const ResolvedFeature& feature, double api_value) {
  double value = feature.is_period ? (api_value > 0.0 ? 1.0 / api_value : 0.0) : api_value;
  return value / feature.api_per_unit;
}

}  // namespace footscan
