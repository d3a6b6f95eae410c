// FOOTSCAN_TEST_TIME_SCALE: unset or empty is 1, a number in [1, 100] is taken, anything else
// is an error naming the variable; budgets are multiplied by it.
#include "core/test_time_scale.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cstdlib>

namespace footscan {
namespace {

using ::testing::HasSubstr;

class TestTimeScaleTest : public ::testing::Test {
 protected:
  void TearDown() override { ::unsetenv(kTestTimeScaleVariable); }
  static void Set(const char* value) { ::setenv(kTestTimeScaleVariable, value, 1); }
};

TEST_F(TestTimeScaleTest, UnsetOrEmptyIsOne) {
  ::unsetenv(kTestTimeScaleVariable);
  EXPECT_EQ(TestTimeScale(), 1.0);
  Set("");
  EXPECT_EQ(TestTimeScale(), 1.0);
  EXPECT_EQ(ScaledBudget(std::chrono::seconds(3)), std::chrono::milliseconds(3000));
}

TEST_F(TestTimeScaleTest, ANumberScalesBudgets) {
  Set("10");
  EXPECT_EQ(TestTimeScale(), 10.0);
  EXPECT_EQ(ScaledBudget(std::chrono::seconds(30)), std::chrono::milliseconds(300000));
  Set("2.5");
  EXPECT_EQ(ScaledBudget(std::chrono::milliseconds(200)), std::chrono::milliseconds(500));
}

TEST_F(TestTimeScaleTest, BadValuesNameTheVariable) {
  for (const char* bad : {"fast", "0.5", "0", "-3", "1000", "10x", "nan"}) {
    Set(bad);
    try {
      (void)TestTimeScale();
      ADD_FAILURE() << "accepted '" << bad << "'";
    } catch (const InvalidArgument& e) {
      EXPECT_THAT(e.what(), HasSubstr("FOOTSCAN_TEST_TIME_SCALE = '" + std::string(bad) + "'"));
      EXPECT_THAT(e.what(), HasSubstr("[1, 100]"));
    }
  }
}

}  // namespace
}  // namespace footscan
