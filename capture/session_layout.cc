#include "capture/session_layout.h"

#include <fmt/format.h>

#include "core/error.h"
#include "core/json_io.h"

namespace footscan {

namespace {

// Runs a throwing core/ helper and turns its exception into a Status (capture never throws).
template <typename F>
Status Guard(StatusCode code, F&& body) {
  try {
    body();
    return Status::Ok();
  } catch (const ParseError& e) {
    return Status(StatusCode::kDataLoss, e.what());
  } catch (const IoError& e) {
    return Status(code, e.what());
  } catch (const std::exception& e) {
    return Status(StatusCode::kInternal, e.what());
  }
}

FramesetGrouping::Mode ParseMode(const JsonReader& reader, const std::string& key) {
  const auto name = reader.Get<std::string>(key);
  for (auto mode : {FramesetGrouping::Mode::kAuto, FramesetGrouping::Mode::kPulseId,
                    FramesetGrouping::Mode::kTimestamp}) {
    if (GroupingModeName(mode) == name) return mode;
  }
  reader.Fail(key, "expected \"auto\", \"pulse_id\" or \"timestamp\", got \"" + name + "\"");
}

}  // namespace

Status WriteSessionDescription(const std::filesystem::path& session,
                               const SessionDescription& description) {
  nlohmann::json cameras = nlohmann::json::array();
  for (const SessionCamera& c : description.cameras) {
    cameras.push_back({{"id", c.id}, {"name", c.name}, {"uri", c.uri}, {"role", c.role}});
  }
  nlohmann::json doc = {
      {"format", "footscan-session"},
      {"version", kSessionFormatVersion},
      {"start_ns", description.start_ns},
      {"start_monotonic_ns", description.start_monotonic_ns},
      {"cameras", cameras},
      {"grouping",
       {{"mode", GroupingModeName(description.grouping.mode)},
        {"tolerance_s", description.grouping.tolerance_s}}},
  };
  return Guard(StatusCode::kIoError, [&] { WriteJsonFileAtomic(session / kSessionFile, doc); });
}

Expected<SessionDescription> ReadSessionDescription(const std::filesystem::path& session) {
  SessionDescription description;
  Status status = Guard(StatusCode::kNotFound, [&] {
    const std::filesystem::path path = session / kSessionFile;
    const nlohmann::json doc = ReadJsonFile(path);
    JsonReader root(doc, path.string());
    root.ExpectOnlyKeys(
        {"format", "version", "start_ns", "start_monotonic_ns", "cameras", "grouping"});
    if (root.Get<std::string>("format") != "footscan-session") {
      root.Fail("format", "expected \"footscan-session\"");
    }
    if (root.Get<int>("version") != kSessionFormatVersion) {
      root.Fail("version", fmt::format("expected {}", kSessionFormatVersion));
    }
    description.start_ns = root.Get<int64_t>("start_ns");
    description.start_monotonic_ns = root.Get<int64_t>("start_monotonic_ns");
    for (const JsonReader& c : root.Array("cameras")) {
      c.ExpectOnlyKeys({"id", "name", "uri", "role"});
      description.cameras.push_back({c.Get<camera_id_t>("id"), c.Get<std::string>("name"),
                                     c.GetOr<std::string>("uri", ""),
                                     c.GetOr<std::string>("role", "")});
    }
    const JsonReader grouping = root.Object("grouping");
    description.grouping.mode = ParseMode(grouping, "mode");
    description.grouping.tolerance_s = grouping.Get<double>("tolerance_s");
    if (!(description.grouping.tolerance_s > 0)) grouping.Fail("tolerance_s", "expected > 0");
  });
  if (!status.ok()) return status;
  return description;
}

nlohmann::json ManifestToJson(const SessionManifest& m) {
  nlohmann::json cameras = nlohmann::json::array();
  for (const ManifestCamera& c : m.cameras) {
    nlohmann::json segments = nlohmann::json::array();
    for (const SegmentInfo& s : c.segments) {
      segments.push_back({{"file", s.file}, {"number", s.number}, {"frames", s.frames},
                          {"bytes", s.bytes}});
    }
    cameras.push_back({{"id", c.id}, {"name", c.name}, {"frames", c.frames},
                       {"sequence_gaps", c.sequence_gaps}, {"queue_drops", c.queue_drops},
                       {"error", c.error}, {"segments", segments}});
  }
  return {
      {"format", "footscan-session-manifest"},
      {"version", kSessionFormatVersion},
      {"state", m.state},
      {"stop_reason", m.stop_reason},
      {"start_ns", m.start_ns},
      {"end_ns", m.end_ns},
      {"cameras", cameras},
      {"framesets",
       {{"grouping", m.grouping_used}, {"count", m.framesets},
        {"complete", m.complete_framesets}, {"missing_pulses", m.missing_pulses}}},
      {"index", m.has_index ? nlohmann::json{{"file", kIndexFile}, {"crc32c", m.index_crc32c}}
                            : nlohmann::json(nullptr)},
      {"recorder", m.recorder},
  };
}

Status WriteManifest(const std::filesystem::path& session, const SessionManifest& manifest) {
  return Guard(StatusCode::kIoError,
               [&] { WriteJsonFileAtomic(session / kManifestFile, ManifestToJson(manifest)); });
}

Expected<SessionManifest> ReadManifest(const std::filesystem::path& session) {
  SessionManifest m;
  Status status = Guard(StatusCode::kNotFound, [&] {
    const std::filesystem::path path = session / kManifestFile;
    const nlohmann::json doc = ReadJsonFile(path);
    JsonReader root(doc, path.string());
    root.ExpectOnlyKeys({"format", "version", "state", "stop_reason", "start_ns", "end_ns",
                         "cameras", "framesets", "index", "recorder"});
    if (root.Get<std::string>("format") != "footscan-session-manifest") {
      root.Fail("format", "expected \"footscan-session-manifest\"");
    }
    if (root.Get<int>("version") != kSessionFormatVersion) {
      root.Fail("version", fmt::format("expected {}", kSessionFormatVersion));
    }
    m.state = root.Get<std::string>("state");
    if (m.state != "complete" && m.state != "recovered") {
      root.Fail("state", "expected \"complete\" or \"recovered\"");
    }
    m.stop_reason = root.Get<std::string>("stop_reason");
    m.start_ns = root.Get<int64_t>("start_ns");
    m.end_ns = root.Get<int64_t>("end_ns");
    for (const JsonReader& c : root.Array("cameras")) {
      ManifestCamera camera{c.Get<camera_id_t>("id"), c.Get<std::string>("name"),
                            c.Get<uint64_t>("frames"), c.Get<uint64_t>("sequence_gaps"),
                            c.Get<uint64_t>("queue_drops"), c.Get<std::string>("error"), {}};
      for (const JsonReader& s : c.Array("segments")) {
        camera.segments.push_back({s.Get<std::string>("file"), s.Get<uint32_t>("number"),
                                   s.Get<uint64_t>("frames"), s.Get<uint64_t>("bytes")});
      }
      m.cameras.push_back(std::move(camera));
    }
    const JsonReader framesets = root.Object("framesets");
    m.grouping_used = framesets.Get<std::string>("grouping");
    m.framesets = framesets.Get<uint64_t>("count");
    m.complete_framesets = framesets.Get<uint64_t>("complete");
    m.missing_pulses = framesets.Get<uint64_t>("missing_pulses");
    m.has_index = root.Has("index") && !root.value().at("index").is_null();
    if (m.has_index) m.index_crc32c = root.Object("index").Get<uint32_t>("crc32c");
    if (root.Has("recorder")) m.recorder = root.value().at("recorder");
  });
  if (!status.ok()) return status;
  return m;
}

}  // namespace footscan
