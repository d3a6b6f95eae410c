#include "drivers/internal/validation.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

namespace footscan {

void AdjustDouble(std::string_view name, double& value, double min, double max, double step,
                  ValidationResult& result) {
  if (!std::isfinite(value)) {
    result.problems.push_back(fmt::format("{} = {}: must be a finite number", name, value));
    return;
  }
  // GenICam floats without pMin/pMax report +-DBL_MAX (or inf): treat those as unbounded.
  constexpr double kHuge = 1e300;
  const bool has_min = std::isfinite(min) && min > -kHuge;
  const bool has_max = std::isfinite(max) && max < kHuge;
  double adjusted = value;
  if (has_min) adjusted = std::max(adjusted, min);
  if (has_max) adjusted = std::min(adjusted, max);
  std::string why = adjusted != value ? fmt::format("device range [{}, {}]", min, max) : "";
  // A float without <Inc> reports DBL_MIN as its increment: no step.
  const double scale = std::max({std::abs(has_min ? min : 0.0), std::abs(has_max ? max : 0.0), 1e-9});
  if (std::isfinite(step) && step > 1e-12 * scale && step < kHuge) {
    const double base = has_min ? min : 0.0;
    double rounded = base + std::round((adjusted - base) / step) * step;
    if (has_max && rounded > max) rounded -= step;
    if (std::abs(rounded - adjusted) > 1e-12 * std::max(1.0, std::abs(adjusted))) {
      why += fmt::format("{}device step {}", why.empty() ? "" : ", ", step);
    }
    adjusted = rounded;
  }
  if (std::abs(adjusted - value) > 1e-9 * std::max(std::abs(value), 1e-12)) {
    result.adjustments.push_back(fmt::format("{}: {} -> {} ({})", name, value, adjusted, why));
  }
  value = adjusted;
}

void AdjustInt(std::string_view name, int& value, int min, int max, int step,
               ValidationResult& result) {
  int adjusted = std::clamp(value, min, max);
  std::string why = adjusted != value ? fmt::format("device range [{}, {}]", min, max) : "";
  if (step > 1) {
    int rounded = min + (adjusted - min) / step * step;
    if (rounded != adjusted) why += fmt::format("{}device step {}", why.empty() ? "" : ", ", step);
    adjusted = rounded;
  }
  if (adjusted != value) {
    result.adjustments.push_back(fmt::format("{}: {} -> {} ({})", name, value, adjusted, why));
  }
  value = adjusted;
}

void AdjustRoi(Roi& roi, int sensor_width, int sensor_height, int offset_step, int size_step,
               int min_size, ValidationResult& result) {
  if (roi.width == 0 || roi.height == 0) {
    roi = Roi{0, 0, sensor_width, sensor_height};
    return;
  }
  if (roi.width < 0 || roi.height < 0 || roi.x < 0 || roi.y < 0) {
    result.problems.push_back(fmt::format("roi = {}x{}+{}+{}: offsets and sizes must be >= 0",
                                          roi.width, roi.height, roi.x, roi.y));
    return;
  }
  size_step = std::max(size_step, 1);
  min_size = std::max(min_size, size_step);
  AdjustInt("roi.width", roi.width, min_size, sensor_width, size_step, result);
  AdjustInt("roi.height", roi.height, min_size, sensor_height, size_step, result);
  AdjustInt("roi.x", roi.x, 0, sensor_width - roi.width, offset_step, result);
  AdjustInt("roi.y", roi.y, 0, sensor_height - roi.height, offset_step, result);
}

void CheckPixelFormat(PixelFormat format, const std::vector<PixelFormat>& supported,
                      ValidationResult& result) {
  if (std::find(supported.begin(), supported.end(), format) != supported.end()) return;
  std::vector<std::string_view> names;
  for (PixelFormat f : supported) names.push_back(PixelFormatName(f));
  result.problems.push_back(fmt::format("pixel_format = {}: not supported (device offers: {})",
                                        PixelFormatName(format), fmt::join(names, ", ")));
}

void CheckTriggerMode(TriggerMode mode, const std::vector<TriggerMode>& supported,
                      ValidationResult& result) {
  if (std::find(supported.begin(), supported.end(), mode) != supported.end()) return;
  std::vector<std::string_view> names;
  for (TriggerMode m : supported) names.push_back(TriggerModeName(m));
  result.problems.push_back(fmt::format("trigger_mode = {}: not supported (device offers: {})",
                                        TriggerModeName(mode), fmt::join(names, ", ")));
}

}  // namespace footscan
