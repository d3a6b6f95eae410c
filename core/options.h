// Checks for options structs, producing the messages STYLE.md asks for:
//   ReconOptions::voxel_size_m = -0.001: must be > 0
//
//   void ReconOptions::Check() const {
//     OptionChecker check("ReconOptions");
//     check.Greater("voxel_size_m", voxel_size_m, 0.0);
//     check.InRange("truncation_voxels", truncation_voxels, 1, 20);
//   }
// Each check throws InvalidArgument at the first failure.
#pragma once

#include <fmt/format.h>

#include <string>
#include <string_view>

#include "core/error.h"

namespace footscan {

class OptionChecker {
 public:
  explicit OptionChecker(std::string_view struct_name) : struct_name_(struct_name) {}

  template <typename T>
  void Greater(std::string_view field, const T& value, const T& bound) const {
    if (!(value > bound)) Fail(field, value, fmt::format("must be > {}", bound));
  }
  template <typename T>
  void GreaterEqual(std::string_view field, const T& value, const T& bound) const {
    if (!(value >= bound)) Fail(field, value, fmt::format("must be >= {}", bound));
  }
  template <typename T>
  void Less(std::string_view field, const T& value, const T& bound) const {
    if (!(value < bound)) Fail(field, value, fmt::format("must be < {}", bound));
  }
  template <typename T>
  void InRange(std::string_view field, const T& value, const T& low, const T& high) const {
    if (!(value >= low && value <= high)) {
      Fail(field, value, fmt::format("must be in [{}, {}]", low, high));
    }
  }
  void NotEmpty(std::string_view field, std::string_view value) const {
    if (value.empty()) Fail(field, "\"\"", "must not be empty");
  }
  // A custom condition: check.That("min_depth_m", min_depth_m, min_depth_m < max_depth_m,
  //                                "must be < max_depth_m");
  template <typename T>
  void That(std::string_view field, const T& value, bool condition,
            std::string_view expectation) const {
    if (!condition) Fail(field, value, expectation);
  }

 private:
  template <typename T>
  [[noreturn]] void Fail(std::string_view field, const T& value,
                         std::string_view expectation) const {
    throw InvalidArgument(fmt::format("{}::{} = {}: {}", struct_name_, field, value, expectation));
  }

  std::string struct_name_;
};

}  // namespace footscan
