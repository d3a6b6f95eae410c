// One logging facade for the whole project (spdlog underneath), with a category per module.
// Levels come from the environment variable FOOTSCAN_LOG, a comma-separated list of
// `category:level` or a bare `level` for all categories, e.g.
//   FOOTSCAN_LOG=capture:debug,calib:info      FOOTSCAN_LOG=warn
// Levels: trace, debug, info, warn, error, critical, off. The default is info; the CLI's
// --log-level overrides the default for every category not named in FOOTSCAN_LOG.
// Logs go to stderr, so stdout stays free for results and --json summaries.
//
//   FOOTSCAN_LOG_INFO("calib", "solved {} cameras, RMS {:.3f} px", n, rms);
#pragma once

#include <spdlog/spdlog.h>

#include <memory>
#include <string>
#include <string_view>

namespace footscan {

// The logger of a category ("core", "drivers", "capture", ...), created on first use with
// its level from FOOTSCAN_LOG. Thread-safe.
spdlog::logger& Logger(std::string_view category);

// Parses a FOOTSCAN_LOG value and applies it to existing and future loggers. Throws
// InvalidArgument naming the bad entry ("FOOTSCAN_LOG: 'capture:loud': unknown level ...").
void ConfigureLogging(std::string_view spec);

// Default level for categories that FOOTSCAN_LOG does not name (the CLI's --log-level).
void SetDefaultLogLevel(spdlog::level::level_enum level);

// "debug" -> spdlog::level::debug; throws InvalidArgument for an unknown name.
spdlog::level::level_enum ParseLogLevel(std::string_view name);

}  // namespace footscan

#define FOOTSCAN_LOG_TRACE(category, ...) ::footscan::Logger(category).trace(__VA_ARGS__)
#define FOOTSCAN_LOG_DEBUG(category, ...) ::footscan::Logger(category).debug(__VA_ARGS__)
#define FOOTSCAN_LOG_INFO(category, ...) ::footscan::Logger(category).info(__VA_ARGS__)
#define FOOTSCAN_LOG_WARN(category, ...) ::footscan::Logger(category).warn(__VA_ARGS__)
#define FOOTSCAN_LOG_ERROR(category, ...) ::footscan::Logger(category).error(__VA_ARGS__)
