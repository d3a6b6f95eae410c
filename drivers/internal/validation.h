// Helpers that backends use in CameraDevice::Validate() to clamp and round configuration
// fields to a device's range and increment, recording what they changed in a
// ValidationResult (so every backend reports adjustments in the same words).
#pragma once

#include <string_view>
#include <vector>

#include "drivers/camera.h"

namespace footscan {

// Clamps `value` to [min, max] and, if step > 0, rounds it to min + k * step (to nearest).
// Records "<name>: <old> -> <new> (<why>)" when it changes by more than 1e-9 relative.
void AdjustDouble(std::string_view name, double& value, double min, double max, double step,
                  ValidationResult& result);
// The same for integers, rounding down to min + k * step.
void AdjustInt(std::string_view name, int& value, int min, int max, int step,
               ValidationResult& result);
// Fits `roi` onto a sensor of sensor_width x sensor_height with offset/size increments
// (width == 0 or height == 0 means the full sensor, not an adjustment).
void AdjustRoi(Roi& roi, int sensor_width, int sensor_height, int offset_step, int size_step,
               int min_size, ValidationResult& result);
// Records a problem unless `format` is in `supported`.
void CheckPixelFormat(PixelFormat format, const std::vector<PixelFormat>& supported,
                      ValidationResult& result);
// Records a problem unless `mode` is in `supported`.
void CheckTriggerMode(TriggerMode mode, const std::vector<TriggerMode>& supported,
                      ValidationResult& result);

}  // namespace footscan
