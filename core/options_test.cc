#include "core/options.h"

#include <gtest/gtest.h>

namespace footscan {
namespace {

struct ReconOptions {
  double voxel_size_m = 0.001;  // TSDF voxel edge, metres, > 0
  int truncation_voxels = 4;    // TSDF truncation, voxels, [1, 20]
  std::string backend = "footscan";

  void Check() const {
    OptionChecker check("ReconOptions");
    check.Greater("voxel_size_m", voxel_size_m, 0.0);
    check.InRange("truncation_voxels", truncation_voxels, 1, 20);
    check.NotEmpty("backend", backend);
  }
};

std::string MessageOf(const ReconOptions& options) {
  try {
    options.Check();
  } catch (const InvalidArgument& e) {
    return e.what();
  }
  return "";
}

TEST(OptionChecker, ValidOptionsPass) { EXPECT_NO_THROW(ReconOptions().Check()); }

TEST(OptionChecker, MessageNamesStructFieldValueAndExpectation) {
  ReconOptions options;
  options.voxel_size_m = -0.001;
  EXPECT_EQ(MessageOf(options), "ReconOptions::voxel_size_m = -0.001: must be > 0");
  options = ReconOptions();
  options.truncation_voxels = 30;
  EXPECT_EQ(MessageOf(options), "ReconOptions::truncation_voxels = 30: must be in [1, 20]");
  options = ReconOptions();
  options.backend = "";
  EXPECT_EQ(MessageOf(options), "ReconOptions::backend = \"\": must not be empty");
}

TEST(OptionChecker, NanFailsEveryComparison) {
  ReconOptions options;
  options.voxel_size_m = std::nan("");
  EXPECT_THROW(options.Check(), InvalidArgument);
}

}  // namespace
}  // namespace footscan
