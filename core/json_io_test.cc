#include "core/json_io.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "core/file_util.h"

namespace footscan {
namespace {

class JsonIoTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("footscan_json_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::filesystem::path Write(const std::string& name, const std::string& text) {
    std::ofstream(dir_ / name) << text;
    return dir_ / name;
  }
  std::filesystem::path dir_;
};

std::string ErrorOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

TEST_F(JsonIoTest, SyntaxErrorNamesFileLineAndColumn) {
  const auto path = Write("bad.json", "{\n  \"a\": 1,\n  \"b\": ]\n}\n");
  const std::string message = ErrorOf([&] { ReadJsonFile(path); });
  EXPECT_NE(message.find("bad.json: line 3, column 8"), std::string::npos) << message;
}

TEST_F(JsonIoTest, MissingFileIsAnIoError) {
  EXPECT_THROW(ReadJsonFile(dir_ / "none.json"), IoError);
}

TEST_F(JsonIoTest, ReaderNamesJsonPathOfBadValue) {
  const auto path = Write("rig.json", R"({"cameras": [{"fx": 1700}, {"fx": "wide"}]})");
  const nlohmann::json doc = ReadJsonFile(path);
  const JsonReader root(doc, path.filename().string());
  const auto cameras = root.Array("cameras");
  ASSERT_EQ(cameras.size(), 2u);
  EXPECT_DOUBLE_EQ(cameras[0].Get<double>("fx"), 1700.0);
  EXPECT_EQ(ErrorOf([&] { cameras[1].Get<double>("fx"); }),
            "rig.json: /cameras/1/fx: expected a number, got string \"wide\"");
  EXPECT_EQ(ErrorOf([&] { cameras[0].Get<double>("fy"); }),
            "rig.json: /cameras/0/fy: missing (required)");
  EXPECT_DOUBLE_EQ(cameras[0].GetOr<double>("fy", 5.0), 5.0);
}

TEST_F(JsonIoTest, IntegersAndUnsignedAreChecked) {
  const nlohmann::json doc = nlohmann::json::parse(R"({"n": 2.5, "id": -3, "ok": 4})");
  const JsonReader root(doc, "x.json");
  EXPECT_EQ(root.Get<int>("ok"), 4);
  EXPECT_EQ(ErrorOf([&] { root.Get<int>("n"); }), "x.json: /n: expected an integer, got number 2.5");
  EXPECT_EQ(ErrorOf([&] { root.Get<uint32_t>("id"); }),
            "x.json: /id: expected a non-negative integer, got number -3");
}

TEST_F(JsonIoTest, NumbersChecksLength) {
  const nlohmann::json doc = nlohmann::json::parse(R"({"t": [1, 2]})");
  const JsonReader root(doc, "x.json");
  EXPECT_EQ(root.Numbers("t", 2), (std::vector<double>{1, 2}));
  EXPECT_EQ(ErrorOf([&] { root.Numbers("t", 3); }),
            "x.json: /t: expected an array of 3 numbers, got 2 elements");
}

TEST_F(JsonIoTest, UnknownKeysAreRejected) {
  const nlohmann::json doc = nlohmann::json::parse(R"({"focal": 1, "focall": 2})");
  const JsonReader root(doc, "x.json");
  EXPECT_EQ(ErrorOf([&] { root.ExpectOnlyKeys({"focal"}); }),
            "x.json: /focall: unknown field (expected one of: focal)");
}

TEST_F(JsonIoTest, AtomicWriteRoundTripsAndLeavesNoTemporary) {
  const auto path = dir_ / "out.json";
  const nlohmann::json value = {{"version", 1}, {"name", "lab"}};
  WriteJsonFileAtomic(path, value);
  EXPECT_EQ(ReadJsonFile(path), value);
  size_t files = 0;
  for (const auto& entry : std::filesystem::directory_iterator(dir_)) {
    (void)entry;
    ++files;
  }
  EXPECT_EQ(files, 1u);
}

TEST_F(JsonIoTest, AtomicWriteIntoMissingFolderFailsClearly) {
  const std::string message =
      ErrorOf([&] { WriteFileAtomic(dir_ / "no" / "such" / "x.json", "{}"); });
  EXPECT_NE(message.find("cannot create"), std::string::npos) << message;
}

}  // namespace
}  // namespace footscan
