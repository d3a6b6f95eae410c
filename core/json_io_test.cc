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

// Found by fuzz/json_fuzz: a number beyond double's range threw nlohmann's out_of_range out of
// ReadJsonFile (std::terminate in the fuzzer); it is a ParseError naming the file.
TEST_F(JsonIoTest, NumberOutOfRangeIsAParseError) {
  const auto path = Write("huge.json", "{\"fx\": 777.777777e77777}");
  try {
    ReadJsonFile(path);
    ADD_FAILURE() << "expected a ParseError";
  } catch (const ParseError& e) {
    const std::string message = e.what();
    EXPECT_NE(message.find(path.string()), std::string::npos) << message;
    EXPECT_NE(message.find("number overflow"), std::string::npos) << message;
  }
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

// Values outside the target type are errors, not silently wrapped (found by fuzz/json_fuzz).
TEST_F(JsonIoTest, IntegersOutsideTheTypeAreRejected) {
  const nlohmann::json doc = nlohmann::json::parse(
      R"({"id": 4294967297, "big": 18446744073709551615, "low": -2147483649, "ok": 4294967295})");
  const JsonReader root(doc, "x.json");
  EXPECT_EQ(root.Get<uint32_t>("ok"), 4294967295u);
  EXPECT_EQ(root.Get<uint64_t>("big"), 18446744073709551615ull);
  EXPECT_EQ(root.Get<int64_t>("low"), -2147483649ll);
  EXPECT_EQ(ErrorOf([&] { root.Get<uint32_t>("id"); }),
            "x.json: /id: expected an integer in 0..4294967295, got number 4294967297");
  EXPECT_EQ(ErrorOf([&] { root.Get<int>("low"); }),
            "x.json: /low: expected an integer in -2147483648..2147483647, got number "
            "-2147483649");
  EXPECT_EQ(ErrorOf([&] { root.Get<int64_t>("big"); }),
            "x.json: /big: expected an integer in -9223372036854775808..9223372036854775807, got "
            "number 18446744073709551615");
  EXPECT_EQ(ErrorOf([&] { root.GetOr<uint16_t>("ok", 1); }),
            "x.json: /ok: expected an integer in 0..65535, got number 4294967295");
}

// A bad value is described in a few bytes: deep or big containers by their size (dumping
// 100000 nested arrays recursed until the stack overflowed), long strings cut on a UTF-8
// character boundary so the message itself stays valid UTF-8.
TEST_F(JsonIoTest, BadValuesAreDescribedBrieflyAndInValidUtf8) {
  const size_t depth = 100000;
  const auto path = Write("deep.json", "{\"x\": " + std::string(depth, '[') + std::string(depth, ']') +
                                           ", \"s\": \"" + std::string(35, 'a') + "\u00e9\u00e9\u00e9\"}");
  const nlohmann::json doc = ReadJsonFile(path);
  const JsonReader root(doc, "deep.json");
  EXPECT_EQ(ErrorOf([&] { root.Get<int>("x"); }),
            "deep.json: /x: expected an integer, got array of size 1");
  EXPECT_EQ(ErrorOf([&] { root.Object("x"); }),
            "deep.json: /x: expected an object, got array of size 1");
  const std::string message = ErrorOf([&] { root.Get<double>("s"); });
  EXPECT_TRUE(message.ends_with("got string \"" + std::string(35, 'a') + "...")) << message;
  EXPECT_NO_THROW((void)nlohmann::json(message).dump()) << "message is not valid UTF-8";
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
