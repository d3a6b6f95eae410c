#include "core/logging.h"

#include <gtest/gtest.h>

#include "core/error.h"

namespace footscan {
namespace {

TEST(Logging, SpecSetsCategoryLevels) {
  ConfigureLogging("capture:debug,calib:error");
  EXPECT_EQ(Logger("capture").level(), spdlog::level::debug);
  EXPECT_EQ(Logger("calib").level(), spdlog::level::err);
  // Loggers created later pick their level up too.
  ConfigureLogging("recon_test_category:trace");
  EXPECT_EQ(Logger("recon_test_category").level(), spdlog::level::trace);
}

TEST(Logging, BareLevelSetsTheDefault) {
  ConfigureLogging("warn");
  EXPECT_EQ(Logger("a_new_category").level(), spdlog::level::warn);
  EXPECT_EQ(Logger("capture").level(), spdlog::level::debug);  // named earlier: kept
  SetDefaultLogLevel(spdlog::level::info);
}

TEST(Logging, BadSpecNamesTheEntry) {
  try {
    ConfigureLogging("capture:loud");
    FAIL();
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("'loud'"), std::string::npos) << e.what();
  }
  EXPECT_THROW(ConfigureLogging(":debug"), InvalidArgument);
}

}  // namespace
}  // namespace footscan
