#include "core/status.h"

#include <gtest/gtest.h>

#include <memory>
#include <string>

namespace footscan {
namespace {

Expected<int> ParsePositive(int value) {
  if (value <= 0) return Status(StatusCode::kInvalidArgument, "value must be > 0");
  return value;
}

TEST(Status, DefaultIsOk) {
  const Status status;
  EXPECT_TRUE(status.ok());
  EXPECT_EQ(status.ToString(), "ok");
}

TEST(Status, ToStringNamesCodeAndMessage) {
  const Status status(StatusCode::kTimeout, "camera sim:cam0 delivered no frame within 100 ms");
  EXPECT_FALSE(status.ok());
  EXPECT_EQ(status.ToString(), "timeout: camera sim:cam0 delivered no frame within 100 ms");
  EXPECT_EQ(status.WithContext("recorder").message(),
            "recorder: camera sim:cam0 delivered no frame within 100 ms");
  EXPECT_EQ(status.WithContext("recorder").code(), StatusCode::kTimeout);
}

TEST(Status, EveryCodeHasAName) {
  for (int code = 0; code <= static_cast<int>(StatusCode::kInternal); ++code) {
    EXPECT_NE(StatusCodeName(static_cast<StatusCode>(code)), "unknown") << code;
  }
}

TEST(Expected, HoldsValueOrStatus) {
  const Expected<int> good = ParsePositive(3);
  ASSERT_TRUE(good);
  EXPECT_EQ(*good, 3);
  EXPECT_TRUE(good.status().ok());
  const Expected<int> bad = ParsePositive(-1);
  ASSERT_FALSE(bad);
  EXPECT_EQ(bad.status().code(), StatusCode::kInvalidArgument);
}

TEST(Expected, MovesOutMoveOnlyValues) {
  Expected<std::unique_ptr<int>> holder(std::make_unique<int>(7));
  std::unique_ptr<int> value = *std::move(holder);
  ASSERT_NE(value, nullptr);
  EXPECT_EQ(*value, 7);
}

}  // namespace
}  // namespace footscan
