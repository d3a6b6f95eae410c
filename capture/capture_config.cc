#include "capture/capture_config.h"

#include <fmt/format.h>

#include <set>

#include "core/error.h"
#include "core/json_io.h"

namespace footscan {

namespace {

CaptureCamera ParseCamera(const JsonReader& c, camera_id_t default_id, const CaptureConfig& cfg) {
  c.ExpectOnlyKeys({"name", "uri", "role", "id", "pixel_format", "roi", "exposure_s", "gain_db",
                    "buffer_count", "trigger_line", "packet_size_bytes"});
  CaptureCamera camera;
  camera.name = c.Get<std::string>("name");
  if (camera.name.empty() || camera.name.find_first_of("/\\ ") != std::string::npos) {
    c.Fail("name", "expected a non-empty name without '/', '\\' or spaces");
  }
  camera.uri = c.Get<std::string>("uri");
  if (camera.uri.find(':') == std::string::npos) c.Fail("uri", "expected \"<scheme>:<id>\"");
  camera.role = c.GetOr<std::string>("role", "");
  CameraConfiguration& config = camera.config;
  config.camera_id = c.GetOr<camera_id_t>("id", default_id);
  const auto format_name = c.GetOr<std::string>("pixel_format", "Mono8");
  const std::optional<PixelFormat> format = ParsePixelFormat(format_name);
  if (!format) c.Fail("pixel_format", "expected a PFNC name such as \"Mono8\", got \"" + format_name + "\"");
  config.pixel_format = *format;
  if (c.Has("roi")) {
    const std::vector<double> roi = c.Numbers("roi", 4);
    for (double v : roi) {
      if (v < 0 || v != static_cast<int>(v)) c.Fail("roi", "expected 4 integers >= 0 [x, y, width, height]");
    }
    config.roi = {static_cast<int>(roi[0]), static_cast<int>(roi[1]), static_cast<int>(roi[2]),
                  static_cast<int>(roi[3])};
  }
  config.exposure_s = c.GetOr<double>("exposure_s", 0.002);
  if (!(config.exposure_s > 0) || config.exposure_s * cfg.frame_rate_hz > 1.0) {
    c.Fail("exposure_s", fmt::format("expected a number > 0 and <= 1 / frame_rate_hz = {} s, got {}",
                                     1.0 / cfg.frame_rate_hz, config.exposure_s));
  }
  config.gain_db = c.GetOr<double>("gain_db", 0.0);
  if (!(config.gain_db >= 0)) c.Fail("gain_db", "expected a number >= 0");
  config.buffer_count = c.GetOr<int>("buffer_count", 16);
  if (config.buffer_count < 2 || config.buffer_count > 256) c.Fail("buffer_count", "expected 2..256");
  config.trigger_line = c.GetOr<std::string>("trigger_line", "");
  config.packet_size_bytes = c.GetOr<int>("packet_size_bytes", 0);
  config.trigger_mode = cfg.trigger_uri.empty()             ? TriggerMode::kFreeRun
                        : cfg.trigger_uri.rfind("software:", 0) == 0 ? TriggerMode::kSoftware
                                                            : TriggerMode::kHardware;
  config.frame_rate_hz = cfg.frame_rate_hz;
  return camera;
}

void ParseWriter(const JsonReader& w, CaptureConfig& cfg) {
  w.ExpectOnlyKeys({"queue_frames", "direct_io", "segment_max_bytes", "preallocate_bytes",
                    "sync_interval_s", "reserve_bytes"});
  cfg.queue_frames = w.GetOr<size_t>("queue_frames", cfg.queue_frames);
  if (cfg.queue_frames < 2 || cfg.queue_frames > 4096) w.Fail("queue_frames", "expected 2..4096");
  cfg.writer.direct_io = w.GetOr<bool>("direct_io", cfg.writer.direct_io);
  cfg.writer.segment_max_bytes = w.GetOr<uint64_t>("segment_max_bytes", cfg.writer.segment_max_bytes);
  if (cfg.writer.segment_max_bytes < (1u << 20)) w.Fail("segment_max_bytes", "expected >= 1048576");
  cfg.writer.preallocate_bytes = w.GetOr<uint64_t>("preallocate_bytes", cfg.writer.preallocate_bytes);
  cfg.writer.sync_interval_s = w.GetOr<double>("sync_interval_s", cfg.writer.sync_interval_s);
  if (!(cfg.writer.sync_interval_s >= 0)) w.Fail("sync_interval_s", "expected a number >= 0");
  cfg.reserve_bytes = w.GetOr<uint64_t>("reserve_bytes", cfg.reserve_bytes);
}

void ParseGrouping(const JsonReader& g, CaptureConfig& cfg) {
  g.ExpectOnlyKeys({"mode", "tolerance_s"});
  const auto mode = g.GetOr<std::string>("mode", "auto");
  if (mode == "auto") cfg.grouping.mode = FramesetGrouping::Mode::kAuto;
  else if (mode == "pulse_id") cfg.grouping.mode = FramesetGrouping::Mode::kPulseId;
  else if (mode == "timestamp") cfg.grouping.mode = FramesetGrouping::Mode::kTimestamp;
  else g.Fail("mode", "expected \"auto\", \"pulse_id\" or \"timestamp\", got \"" + mode + "\"");
  cfg.grouping.tolerance_s = g.GetOr<double>("tolerance_s", cfg.grouping.tolerance_s);
  if (!(cfg.grouping.tolerance_s > 0)) g.Fail("tolerance_s", "expected a number > 0");
}

}  // namespace

Expected<CaptureConfig> ParseCaptureConfig(const nlohmann::json& doc, const std::string& file,
                                           const std::filesystem::path& base_dir) {
  CaptureConfig cfg;
  try {
    JsonReader root(doc, file);
    root.ExpectOnlyKeys({"version", "output", "rig", "frame_rate_hz", "duration_s",
                         "frame_count", "trigger", "cameras", "grouping", "writer"});
    if (root.Get<int>("version") != kCaptureConfigVersion) {
      root.Fail("version", fmt::format("expected {}", kCaptureConfigVersion));
    }
    cfg.output = root.Get<std::string>("output");
    if (cfg.output.empty()) root.Fail("output", "expected a folder path");
    if (cfg.output.is_relative()) cfg.output = base_dir / cfg.output;
    if (root.Has("rig")) {
      cfg.rig_file = root.Get<std::string>("rig");
      if (cfg.rig_file.is_relative()) cfg.rig_file = base_dir / cfg.rig_file;
    }
    cfg.frame_rate_hz = root.Get<double>("frame_rate_hz");
    if (!(cfg.frame_rate_hz > 0 && cfg.frame_rate_hz <= 1000)) {
      root.Fail("frame_rate_hz", "expected a number in (0, 1000]");
    }
    cfg.duration_s = root.GetOr<double>("duration_s", 0.0);
    if (!(cfg.duration_s >= 0)) root.Fail("duration_s", "expected a number >= 0");
    cfg.frame_count = root.GetOr<uint64_t>("frame_count", 0);
    if (root.Has("trigger")) {
      const JsonReader t = root.Object("trigger");
      t.ExpectOnlyKeys({"uri", "pulse_width_s"});
      cfg.trigger_uri = t.GetOr<std::string>("uri", "");
      cfg.trigger.pulse_width_s = t.GetOr<double>("pulse_width_s", cfg.trigger.pulse_width_s);
      if (!(cfg.trigger.pulse_width_s > 0)) t.Fail("pulse_width_s", "expected a number > 0");
    }
    cfg.trigger.rate_hz = cfg.frame_rate_hz;
    cfg.trigger.pulse_count = cfg.frame_count;
    std::set<std::string> names;
    std::set<camera_id_t> ids;
    const std::vector<JsonReader> cameras = root.Array("cameras");
    if (cameras.empty()) root.Fail("cameras", "expected at least one camera");
    for (size_t i = 0; i < cameras.size(); ++i) {
      CaptureCamera camera = ParseCamera(cameras[i], static_cast<camera_id_t>(i), cfg);
      if (!names.insert(camera.name).second) cameras[i].Fail("name", "duplicate camera name");
      if (!ids.insert(camera.config.camera_id).second) cameras[i].Fail("id", "duplicate camera id");
      cfg.cameras.push_back(std::move(camera));
    }
    if (root.Has("grouping")) ParseGrouping(root.Object("grouping"), cfg);
    if (root.Has("writer")) ParseWriter(root.Object("writer"), cfg);
  } catch (const ParseError& e) {
    return Status(StatusCode::kInvalidArgument, e.what());
  }
  return cfg;
}

Expected<CaptureConfig> ReadCaptureConfig(const std::filesystem::path& file) {
  nlohmann::json doc;
  try {
    doc = ReadJsonFile(file);
  } catch (const ParseError& e) {
    return Status(StatusCode::kInvalidArgument, e.what());
  } catch (const Error& e) {
    return Status(StatusCode::kNotFound, e.what());
  }
  return ParseCaptureConfig(doc, file.string(), file.parent_path());
}

nlohmann::json CaptureConfig::ToJson() const {
  nlohmann::json cams = nlohmann::json::array();
  for (const CaptureCamera& c : cameras) {
    cams.push_back({{"name", c.name}, {"uri", c.uri}, {"role", c.role}, {"id", c.config.camera_id},
                    {"pixel_format", PixelFormatName(c.config.pixel_format)},
                    {"roi", {c.config.roi.x, c.config.roi.y, c.config.roi.width, c.config.roi.height}},
                    {"exposure_s", c.config.exposure_s}, {"gain_db", c.config.gain_db},
                    {"buffer_count", c.config.buffer_count}, {"trigger_line", c.config.trigger_line},
                    {"packet_size_bytes", c.config.packet_size_bytes}});
  }
  nlohmann::json doc = {
      {"version", kCaptureConfigVersion}, {"output", output.string()},
      {"frame_rate_hz", frame_rate_hz}, {"duration_s", duration_s}, {"frame_count", frame_count},
      {"trigger", {{"uri", trigger_uri}, {"pulse_width_s", trigger.pulse_width_s}}},
      {"cameras", cams},
      {"grouping", {{"mode", GroupingModeName(grouping.mode)}, {"tolerance_s", grouping.tolerance_s}}},
      {"writer", {{"queue_frames", queue_frames}, {"direct_io", writer.direct_io},
                  {"segment_max_bytes", writer.segment_max_bytes},
                  {"preallocate_bytes", writer.preallocate_bytes},
                  {"sync_interval_s", writer.sync_interval_s}, {"reserve_bytes", reserve_bytes}}},
  };
  if (!rig_file.empty()) doc["rig"] = rig_file.string();
  return doc;
}

}  // namespace footscan
