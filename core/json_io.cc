#include "core/json_io.h"

#include <fmt/format.h>

#include <fstream>
#include <sstream>

#include "core/file_util.h"

namespace footscan {

nlohmann::json ReadJsonFile(const std::filesystem::path& path) {
  const std::string text = ReadFileToString(path);
  try {
    return nlohmann::json::parse(text);
  } catch (const nlohmann::json::parse_error& e) {
    // Translate the byte offset into line:column for people.
    size_t line = 1, column = 1;
    for (size_t i = 0; i + 1 < e.byte && i < text.size(); ++i) {
      if (text[i] == '\n') {
        ++line;
        column = 1;
      } else {
        ++column;
      }
    }
    throw ParseError(path.string(), fmt::format("line {}, column {}", line, column),
                     "invalid JSON (" + std::string(e.what()) + ")");
  } catch (const nlohmann::json::exception& e) {
    // A number beyond double's range ("1e400") is out_of_range, not parse_error (found by
    // fuzz/json_fuzz): still a bad file, not a crash.
    throw ParseError(path.string(), "", "invalid JSON (" + std::string(e.what()) + ")");
  }
}

void WriteJsonFileAtomic(const std::filesystem::path& path, const nlohmann::json& value) {
  WriteFileAtomic(path, value.dump(2) + "\n");
}

JsonReader::JsonReader(const nlohmann::json& value, std::string file, std::string path)
    : value_(&value), file_(std::move(file)), path_(std::move(path)) {}

bool JsonReader::Has(const std::string& key) const {
  return value_->is_object() && value_->contains(key) && !(*value_)[key].is_null();
}

JsonReader JsonReader::Object(const std::string& key) const {
  if (!value_->is_object()) Fail("", "expected an object, got " + Describe(*value_));
  auto it = value_->find(key);
  if (it == value_->end()) Fail(key, "missing (required)");
  JsonReader child(*it, file_, ChildPath(key));
  if (!it->is_object()) child.Fail("", "expected an object, got " + Describe(*it));
  return child;
}

std::vector<JsonReader> JsonReader::Array(const std::string& key) const {
  if (!value_->is_object()) Fail("", "expected an object, got " + Describe(*value_));
  auto it = value_->find(key);
  if (it == value_->end()) Fail(key, "missing (required)");
  if (!it->is_array()) JsonReader(*it, file_, ChildPath(key)).Fail("", "expected an array, got " + Describe(*it));
  std::vector<JsonReader> elements;
  elements.reserve(it->size());
  for (size_t i = 0; i < it->size(); ++i) {
    elements.emplace_back((*it)[i], file_, ChildPath(key) + "/" + std::to_string(i));
  }
  return elements;
}

std::vector<double> JsonReader::Numbers(const std::string& key, size_t n) const {
  std::vector<double> numbers;
  const std::vector<JsonReader> elements = Array(key);
  if (n != 0 && elements.size() != n) {
    Fail(key, fmt::format("expected an array of {} numbers, got {} elements", n, elements.size()));
  }
  numbers.reserve(elements.size());
  for (const JsonReader& element : elements) numbers.push_back(element.As<double>());
  return numbers;
}

void JsonReader::Fail(const std::string& key, const std::string& expectation) const {
  const std::string field = key.empty() ? (path_.empty() ? "/" : path_) : ChildPath(key);
  throw ParseError(file_, field, expectation);
}

void JsonReader::ExpectOnlyKeys(std::initializer_list<const char*> known) const {
  if (!value_->is_object()) return;
  for (auto it = value_->begin(); it != value_->end(); ++it) {
    bool found = false;
    for (const char* k : known) found = found || it.key() == k;
    if (!found) {
      std::string list;
      for (const char* k : known) list += (list.empty() ? "" : ", ") + std::string(k);
      Fail(it.key(), "unknown field (expected one of: " + list + ")");
    }
  }
}

// At most about 40 bytes: a container is described by its size (dumping it whole would cost
// its full size, and recursion as deep as its nesting, to keep 40 characters), and a long
// value is cut on a UTF-8 character boundary so the message stays valid UTF-8.
std::string JsonReader::Describe(const nlohmann::json& value) {
  if (value.is_array()) return fmt::format("array of size {}", value.size());
  if (value.is_object()) return fmt::format("object of size {}", value.size());
  std::string text = value.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
  if (text.size() > 40) {
    size_t cut = 37;
    while (cut > 0 && (static_cast<unsigned char>(text[cut]) & 0xC0) == 0x80) --cut;
    text = text.substr(0, cut) + "...";
  }
  return std::string(value.type_name()) + " " + text;
}

}  // namespace footscan
