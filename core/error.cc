#include "core/error.h"

#include <fmt/format.h>

namespace footscan {

namespace {
std::string FormatParseError(const std::string& file, const std::string& field,
                             const std::string& expectation) {
  if (field.empty()) return fmt::format("{}: {}", file, expectation);
  return fmt::format("{}: {}: {}", file, field, expectation);
}
}  // namespace

ParseError::ParseError(const std::string& file, const std::string& field,
                       const std::string& expectation)
    : Error(FormatParseError(file, field, expectation)), file_(file), field_(field) {}

}  // namespace footscan
