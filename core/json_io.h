// JSON reading that reports where a bad value is: the file and the JSON path
// ("rig.json: /cameras/2/intrinsics/fx: expected a number > 0, got -1700").
//
//   nlohmann::json doc = ReadJsonFile(path);
//   JsonReader root(doc, path);
//   int version = root.Get<int>("version");
//   for (const JsonReader& cam : root.Array("cameras")) { cam.Get<std::string>("name"); }
//
// Writes are atomic (temporary file, fsync, rename): a crash never leaves half a file.
#pragma once

#include <nlohmann/json.hpp>

#include <filesystem>
#include <limits>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "core/error.h"

namespace footscan {

// Reads and parses a JSON file; throws IoError if it cannot be read and ParseError with the
// line and column of a syntax error.
nlohmann::json ReadJsonFile(const std::filesystem::path& path);

// Writes `value` pretty-printed (indent 2) atomically.
void WriteJsonFileAtomic(const std::filesystem::path& path, const nlohmann::json& value);

// A view of one JSON value with its file and path, for error messages.
class JsonReader {
 public:
  JsonReader(const nlohmann::json& value, std::string file, std::string path = "");

  const nlohmann::json& value() const { return *value_; }
  const std::string& path() const { return path_; }
  const std::string& file() const { return file_; }

  bool Has(const std::string& key) const;

  // The member `key`, converted to T; throws ParseError if missing or of the wrong type.
  template <typename T>
  T Get(const std::string& key) const;

  // The member `key` if present, else `fallback`; throws ParseError if of the wrong type.
  template <typename T>
  T GetOr(const std::string& key, const T& fallback) const;

  // Child object (must exist and be an object).
  JsonReader Object(const std::string& key) const;
  // Child array's elements (must exist and be an array).
  std::vector<JsonReader> Array(const std::string& key) const;
  // A numeric array of fixed length n (n = 0: any length).
  std::vector<double> Numbers(const std::string& key, size_t n = 0) const;

  // Converts this value itself to T.
  template <typename T>
  T As() const;

  // Throws ParseError for `key` (or this value when key is empty) with `expectation`.
  [[noreturn]] void Fail(const std::string& key, const std::string& expectation) const;

  // Rejects members not in `known` (catches typos such as "focall").
  void ExpectOnlyKeys(std::initializer_list<const char*> known) const;

 private:
  std::string ChildPath(const std::string& key) const { return path_ + "/" + key; }
  static std::string Describe(const nlohmann::json& value);

  const nlohmann::json* value_;
  std::string file_;
  std::string path_;
};

template <typename T>
T JsonReader::As() const {
  try {
    if constexpr (std::is_floating_point_v<T>) {
      if (!value_->is_number()) throw nlohmann::json::type_error::create(302, "", nullptr);
    } else if constexpr (std::is_integral_v<T> && !std::is_same_v<T, bool>) {
      if (!value_->is_number_integer()) {
        throw nlohmann::json::type_error::create(302, "", nullptr);
      }
      if constexpr (std::is_unsigned_v<T>) {
        if (!value_->is_number_unsigned() && value_->get<long long>() < 0) {
          Fail("", "expected a non-negative integer, got " + Describe(*value_));
        }
      }
      // A value that does not fit T would silently wrap (4294967297 read as camera id 1).
      const bool fits = value_->is_number_unsigned()
                            ? std::in_range<T>(value_->template get<unsigned long long>())
                            : std::in_range<T>(value_->template get<long long>());
      if (!fits) {
        Fail("", "expected an integer in " + std::to_string(std::numeric_limits<T>::min()) +
                     ".." + std::to_string(std::numeric_limits<T>::max()) + ", got " +
                     Describe(*value_));
      }
    }
    return value_->get<T>();
  } catch (const nlohmann::json::exception&) {
    const char* expected = std::is_same_v<T, bool>          ? "a boolean"
                           : std::is_integral_v<T>          ? "an integer"
                           : std::is_floating_point_v<T>    ? "a number"
                           : std::is_same_v<T, std::string> ? "a string"
                                                            : "a value of another type";
    Fail("", std::string("expected ") + expected + ", got " + Describe(*value_));
  }
}

template <typename T>
T JsonReader::Get(const std::string& key) const {
  if (!value_->is_object()) Fail("", "expected an object, got " + Describe(*value_));
  auto it = value_->find(key);
  if (it == value_->end()) Fail(key, "missing (required)");
  return JsonReader(*it, file_, ChildPath(key)).As<T>();
}

template <typename T>
T JsonReader::GetOr(const std::string& key, const T& fallback) const {
  if (!value_->is_object()) Fail("", "expected an object, got " + Describe(*value_));
  auto it = value_->find(key);
  if (it == value_->end() || it->is_null()) return fallback;
  return JsonReader(*it, file_, ChildPath(key)).As<T>();
}

}  // namespace footscan
