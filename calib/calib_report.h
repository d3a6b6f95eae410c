// The summary of a calibration for people (text) and machines (JSON, `footscan calibrate
// --json`): per-camera RMS and corner counts, intrinsics with their standard deviations, the
// plate and its uncertainty, solver figures.
#pragma once

#include <nlohmann/json.hpp>

#include <string>

#include "calib/calibrate.h"

namespace footscan {

nlohmann::json CalibrationSummaryJson(const CalibrationResult& result);
std::string CalibrationSummaryText(const CalibrationResult& result);

}  // namespace footscan
