#include "core/logging.h"

#include <spdlog/sinks/stdout_color_sinks.h>

#include <cstdlib>
#include <map>
#include <mutex>

#include "core/error.h"

namespace footscan {

namespace {

struct LogRegistry {
  std::mutex mutex;
  std::map<std::string, std::shared_ptr<spdlog::logger>, std::less<>> loggers;
  std::map<std::string, spdlog::level::level_enum, std::less<>> category_levels;
  spdlog::level::level_enum default_level = spdlog::level::info;
  bool env_read = false;
  std::shared_ptr<spdlog::sinks::stderr_color_sink_mt> sink =
      std::make_shared<spdlog::sinks::stderr_color_sink_mt>();

  spdlog::level::level_enum LevelFor(std::string_view category) const {
    auto it = category_levels.find(category);
    return it == category_levels.end() ? default_level : it->second;
  }
};

LogRegistry& Registry() {
  static LogRegistry* registry = new LogRegistry();  // never destroyed: usable at exit
  return *registry;
}

std::string_view Trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t')) s.remove_suffix(1);
  return s;
}

// Applies a spec to the registry; the caller holds the mutex.
void ApplySpecLocked(LogRegistry& registry, std::string_view spec) {
  while (!spec.empty()) {
    const size_t comma = spec.find(',');
    std::string_view entry = Trim(spec.substr(0, comma));
    spec = comma == std::string_view::npos ? std::string_view() : spec.substr(comma + 1);
    if (entry.empty()) continue;
    const size_t colon = entry.find(':');
    if (colon == std::string_view::npos) {
      registry.default_level = ParseLogLevel(entry);
    } else {
      const std::string_view category = Trim(entry.substr(0, colon));
      if (category.empty()) {
        throw InvalidArgument("FOOTSCAN_LOG: '" + std::string(entry) +
                              "': expected category:level, e.g. capture:debug");
      }
      registry.category_levels[std::string(category)] = ParseLogLevel(Trim(entry.substr(colon + 1)));
    }
  }
  for (auto& [name, logger] : registry.loggers) logger->set_level(registry.LevelFor(name));
}

void ReadEnvironmentLocked(LogRegistry& registry) {
  if (registry.env_read) return;
  registry.env_read = true;
  if (const char* env = std::getenv("FOOTSCAN_LOG")) {
    try {
      ApplySpecLocked(registry, env);
    } catch (const InvalidArgument& e) {
      // A bad environment must not stop a recording; say so once and keep the defaults.
      registry.sink->log(spdlog::details::log_msg("core", spdlog::level::warn, e.what()));
    }
  }
}

}  // namespace

spdlog::level::level_enum ParseLogLevel(std::string_view name) {
  static const std::pair<std::string_view, spdlog::level::level_enum> kLevels[] = {
      {"trace", spdlog::level::trace}, {"debug", spdlog::level::debug},
      {"info", spdlog::level::info},   {"warn", spdlog::level::warn},
      {"warning", spdlog::level::warn}, {"error", spdlog::level::err},
      {"critical", spdlog::level::critical}, {"off", spdlog::level::off}};
  for (const auto& [level_name, level] : kLevels) {
    if (level_name == name) return level;
  }
  throw InvalidArgument("log level '" + std::string(name) +
                        "': expected one of trace, debug, info, warn, error, critical, off");
}

spdlog::logger& Logger(std::string_view category) {
  LogRegistry& registry = Registry();
  std::lock_guard<std::mutex> lock(registry.mutex);
  ReadEnvironmentLocked(registry);
  auto it = registry.loggers.find(category);
  if (it != registry.loggers.end()) return *it->second;
  auto logger = std::make_shared<spdlog::logger>(std::string(category), registry.sink);
  logger->set_pattern("[%H:%M:%S.%e] [%n] [%^%l%$] %v");
  logger->set_level(registry.LevelFor(category));
  auto [inserted, ok] = registry.loggers.emplace(std::string(category), std::move(logger));
  return *inserted->second;
}

void ConfigureLogging(std::string_view spec) {
  LogRegistry& registry = Registry();
  std::lock_guard<std::mutex> lock(registry.mutex);
  ReadEnvironmentLocked(registry);
  ApplySpecLocked(registry, spec);
}

void SetDefaultLogLevel(spdlog::level::level_enum level) {
  LogRegistry& registry = Registry();
  std::lock_guard<std::mutex> lock(registry.mutex);
  registry.default_level = level;
  ReadEnvironmentLocked(registry);
  for (auto& [name, logger] : registry.loggers) logger->set_level(registry.LevelFor(name));
}

}  // namespace footscan
