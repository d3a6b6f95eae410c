#include "recon/reconstruct_session.h"

#include <fcntl.h>
#include <fmt/format.h>
#include <fmt/ranges.h>
#include <sys/file.h>
#include <tbb/parallel_pipeline.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <chrono>
#include <memory>
#include <optional>

#include "capture/session_reader.h"
#include "core/error.h"
#include "core/json_io.h"
#include "core/logging.h"
#include "core/mesh_io.h"
#include "core/options.h"
#include "core/parallel.h"

namespace footscan {

namespace {

double SecondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

size_t ParseIndex(const std::string& text, const std::string& whole) {
  size_t used = 0;
  unsigned long long value = 0;
  try {
    value = std::stoull(text, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used != text.size() || text.empty() || text.front() == '-') {
    throw InvalidArgument(fmt::format(
        "--frames '{}': expected A:B with frameset indices A < B (either may be left out)", whole));
  }
  return static_cast<size_t>(value);
}

// Holds an exclusive flock on OUT/.lock for the lifetime of a run.
class OutputLock {
 public:
  explicit OutputLock(const std::filesystem::path& out_dir) {
    const std::filesystem::path path = out_dir / ".lock";
    fd_ = ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
    if (fd_ < 0) throw IoError("cannot create " + path.string());
    if (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
      ::close(fd_);
      throw FailedPrecondition(fmt::format(
          "{}: another footscan reconstruct is writing this folder; wait for it or choose "
          "another -o", out_dir.string()));
    }
  }
  ~OutputLock() { ::close(fd_); }
  OutputLock(const OutputLock&) = delete;
  OutputLock& operator=(const OutputLock&) = delete;

 private:
  int fd_ = -1;
};

// Temporaries of files that were being written when an earlier run died ('.'-prefixed).
void RemoveStaleTemporaries(const std::filesystem::path& frames_dir) {
  for (const auto& entry : std::filesystem::directory_iterator(frames_dir)) {
    const std::string name = entry.path().filename().string();
    if (!name.empty() && name.front() == '.') std::filesystem::remove(entry.path());
  }
}

bool SameCap(double a, double b) { return std::isnan(a) ? std::isnan(b) : a == b; }

// The record of a frame an earlier run finished, if it may be kept.
std::optional<ReconFrameRecord> FinishedRecord(const std::filesystem::path& frames_dir,
                                          frameset_id_t frameset, const ReconOptions& options) {
  const std::filesystem::path path = frames_dir / (FrameFileStem(frameset) + ".json");
  if (!std::filesystem::exists(path)) return std::nullopt;
  try {
    ReconFrameRecord record = ReadReconFrameRecord(path);
    if (record.status != ReconFrameStatus::kOk || record.summary.backend != options.backend ||
        record.summary.refraction != options.refraction ||
        !SameCap(record.summary.cap_height_m, options.cap_height_m) ||
        record.frameset != frameset || !std::filesystem::exists(frames_dir / record.mesh_file)) {
      return std::nullopt;
    }
    return record;
  } catch (const Error& error) {
    FOOTSCAN_LOG_WARN("recon", "recomputing frameset {}: {}", frameset, error.what());
    return std::nullopt;
  }
}

void AddStageTimes(FramesetReconSummary& total, const FramesetReconSummary& s) {
  total.num_images += s.num_images;
  total.mask_pixels += s.mask_pixels;
  total.num_pods += s.num_pods;
  total.num_pods_with_depth += s.num_pods_with_depth;
  total.depth_samples += s.depth_samples;
  total.consistent_samples += s.consistent_samples;
  total.num_vertices += s.num_vertices;
  total.num_faces += s.num_faces;
  total.masks_seconds += s.masks_seconds;
  total.depth_seconds += s.depth_seconds;
  total.consistency_seconds += s.consistency_seconds;
  total.fusion_seconds += s.fusion_seconds;
  total.meshing_seconds += s.meshing_seconds;
  total.cleanup_seconds += s.cleanup_seconds;
  total.total_seconds += s.total_seconds;
}

// One frameset on its way through the pipeline.
struct FrameWork {
  ReconFrameRecord record;
  std::vector<CameraImage> images;
  std::string read_error;  // set when the frameset could not be read
  std::chrono::steady_clock::time_point start;
};

// Which session slots have a rig camera; throws nothing, logs what is left out.
std::vector<bool> CalibratedSlots(const SessionReader& reader, const Rig& rig) {
  std::vector<bool> calibrated(reader.num_cameras(), false);
  for (size_t slot = 0; slot < reader.num_cameras(); ++slot) {
    const camera_id_t id = reader.cameras()[slot].id;
    calibrated[slot] = std::any_of(rig.cameras.begin(), rig.cameras.end(),
                                   [&](const RigCamera& c) { return c.id == id; });
    if (!calibrated[slot]) {
      FOOTSCAN_LOG_WARN("recon", "session camera {} '{}' has no calibration in rig '{}'", id,
                        reader.cameras()[slot].name, rig.name);
    }
  }
  return calibrated;
}

}  // namespace

FrameRange ParseFrameRange(const std::string& text) {
  FrameRange range;
  const size_t colon = text.find(':');
  if (colon == std::string::npos) {
    range.first = ParseIndex(text, text);
    range.end = range.first + 1;
    return range;
  }
  if (text.find(':', colon + 1) != std::string::npos) ParseIndex("", text);
  const std::string first = text.substr(0, colon), end = text.substr(colon + 1);
  if (!first.empty()) range.first = ParseIndex(first, text);
  if (!end.empty()) range.end = ParseIndex(end, text);
  if (range.first >= range.end) {
    throw InvalidArgument(fmt::format("--frames '{}': the first index must be below the end", text));
  }
  return range;
}

std::string FrameFileStem(frameset_id_t frameset) { return fmt::format("{:06d}", frameset); }

nlohmann::json ReconFrameRecord::ToJson() const {
  return {{"format", kReconFrameFormat},
          {"version", kReconOutputVersion},
          {"frameset", frameset},
          {"index", index},
          {"time_s", time_s},
          {"status", status == ReconFrameStatus::kOk ? "ok" : "failed"},
          {"error", error},
          {"mesh", mesh_file},
          {"skipped_cameras", skipped_cameras},
          {"seconds", seconds},
          {"summary", summary.ToJson()}};
}

ReconFrameRecord ReconFrameRecord::FromJson(const nlohmann::json& json, const std::string& file) {
  const JsonReader root(json, file);
  if (root.Get<std::string>("format") != kReconFrameFormat) {
    root.Fail("format", fmt::format("expected \"{}\"", kReconFrameFormat));
  }
  if (root.Get<int>("version") != kReconOutputVersion) {
    root.Fail("version", fmt::format("expected {} (this footscan reads only that)", kReconOutputVersion));
  }
  ReconFrameRecord record;
  record.frameset = root.Get<frameset_id_t>("frameset");
  record.index = root.Get<size_t>("index");
  record.time_s = root.Get<double>("time_s");
  const std::string status = root.Get<std::string>("status");
  if (status != "ok" && status != "failed") root.Fail("status", "expected \"ok\" or \"failed\"");
  record.status = status == "ok" ? ReconFrameStatus::kOk : ReconFrameStatus::kFailed;
  record.error = root.Get<std::string>("error");
  record.mesh_file = root.Get<std::string>("mesh");
  if (record.status == ReconFrameStatus::kOk && record.mesh_file.empty()) {
    root.Fail("mesh", "expected the mesh file of a frame whose status is \"ok\"");
  }
  record.skipped_cameras = root.Get<std::vector<camera_id_t>>("skipped_cameras");
  record.seconds = root.Get<double>("seconds");
  record.summary = FramesetReconSummary::FromJson(root.Object("summary"));
  return record;
}

ReconFrameRecord ReadReconFrameRecord(const std::filesystem::path& path) {
  return ReconFrameRecord::FromJson(ReadJsonFile(path), path.string());
}

std::vector<ReconFrameRecord> ReadReconFrameRecords(const std::filesystem::path& out_dir) {
  const std::filesystem::path frames_dir = out_dir / "frames";
  std::vector<ReconFrameRecord> records;
  if (!std::filesystem::is_directory(frames_dir)) return records;
  for (const auto& entry : std::filesystem::directory_iterator(frames_dir)) {
    const std::string name = entry.path().filename().string();
    if (entry.path().extension() != ".json" || name.front() == '.') continue;
    records.push_back(ReadReconFrameRecord(entry.path()));
  }
  std::sort(records.begin(), records.end(),
            [](const ReconFrameRecord& a, const ReconFrameRecord& b) { return a.frameset < b.frameset; });
  return records;
}

void SessionReconOptions::Check() const {
  recon.Check();
  OptionChecker check("SessionReconOptions");
  check.InRange("frames_in_flight", frames_in_flight, 1, 64);
  check.That("frames.first", frames.first, frames.first < frames.end, "must be < frames.end");
}

nlohmann::json SessionReconSummary::ToJson() const {
  nlohmann::json frame_list = nlohmann::json::array();
  for (const ReconFrameRecord& record : records) {
    frame_list.push_back({{"frameset", record.frameset},
                          {"index", record.index},
                          {"status", record.status == ReconFrameStatus::kOk ? "ok" : "failed"},
                          {"error", record.error},
                          {"mesh", record.mesh_file},
                          {"faces", record.summary.num_faces},
                          {"seconds", record.seconds}});
  }
  return {{"format", kReconSummaryFormat},
          {"version", kReconOutputVersion},
          {"session", session},
          {"calibration", calibration},
          {"backend", backend},
          {"num_session_framesets", num_session_framesets},
          {"frames", {{"first", frames.first}, {"end", frames.end}}},
          {"num_computed", num_computed},
          {"num_skipped", num_skipped},
          {"num_ok", num_ok},
          {"num_failed", num_failed},
          {"skipped_cameras", skipped_cameras},
          {"frames_in_flight", frames_in_flight},
          {"threads", threads},
          {"seconds", seconds},
          {"stage_totals", stage_totals.ToJson()},
          {"frame_list", frame_list}};
}

std::string SessionReconSummary::BriefReport() const {
  std::string text = fmt::format(
      "reconstructed framesets {}:{} of {} ({} in the session): {} ok, {} failed; {} computed "
      "now, {} already done; {:.1f} s ({} in flight, {} threads)\n",
      frames.first, frames.end, session, num_session_framesets, num_ok, num_failed, num_computed,
      num_skipped, seconds, frames_in_flight, threads);
  if (num_computed > 0) {
    const FramesetReconSummary& t = stage_totals;
    text += fmt::format(
        "  stage seconds summed over frames: masks {:.2f}, depth {:.2f}, consistency {:.2f}, "
        "fusion {:.2f}, meshing {:.2f}, cleanup {:.2f}\n",
        t.masks_seconds, t.depth_seconds, t.consistency_seconds, t.fusion_seconds,
        t.meshing_seconds, t.cleanup_seconds);
  }
  if (!skipped_cameras.empty()) {
    text += fmt::format("  left out uncalibrated cameras {}\n", fmt::join(skipped_cameras, ", "));
  }
  for (const ReconFrameRecord& record : records) {
    if (record.status == ReconFrameStatus::kFailed) {
      text += fmt::format("  frameset {} failed: {}\n", record.frameset, record.error);
    }
  }
  return text;
}

namespace {

// Runs the frames in `pending` through the pipeline; returns their records in completion order.
std::vector<ReconFrameRecord> RunFrames(const SessionReader& reader, const ReconPipeline& pipeline,
                                   const std::vector<size_t>& pending,
                                   const std::vector<bool>& calibrated, bool skip_uncalibrated,
                                   const std::filesystem::path& frames_dir, int frames_in_flight,
                                   ProgressReporter& progress) {
  std::vector<ReconFrameRecord> done;
  size_t next = 0;
  const auto read = [&](tbb::flow_control& control) -> std::shared_ptr<FrameWork> {
    if (next == pending.size()) {
      control.stop();
      return nullptr;
    }
    auto work = std::make_shared<FrameWork>();
    work->start = std::chrono::steady_clock::now();
    const size_t index = pending[next++];
    work->record.index = index;
    work->record.frameset = reader.frameset_entry(index).id;
    work->record.time_s = reader.FramesetTime(index);
    Expected<Frameset> frameset = reader.ReadFrameset(index);
    if (!frameset) {
      work->read_error = "cannot read the frameset: " + frameset.status().ToString();
      return work;
    }
    for (size_t slot = 0; slot < frameset->frames.size(); ++slot) {
      const camera_id_t id = reader.cameras()[slot].id;
      std::optional<SessionFrame>& frame = frameset->frames[slot];
      if (!frame || (!calibrated[slot] && skip_uncalibrated)) {
        work->record.skipped_cameras.push_back(id);
        continue;
      }
      work->images.push_back({id, std::move(frame->image)});
    }
    if (work->images.empty()) work->read_error = "empty frameset: every camera dropped its frame";
    return work;
  };
  const auto reconstruct = [&](std::shared_ptr<FrameWork> work) -> std::shared_ptr<FrameWork> {
    ReconFrameRecord& record = work->record;
    std::optional<FramesetRecon> recon;
    record.error = work->read_error;
    if (record.error.empty()) {
      try {
        recon = pipeline.Reconstruct(work->images);
      } catch (const std::exception& error) {  // footscan::Error, OpenCV, allocation
        record.error = error.what();
      }
    }
    work->images.clear();
    const std::string stem = FrameFileStem(record.frameset);
    if (recon) {
      record.status = ReconFrameStatus::kOk;
      record.mesh_file = stem + ".ply";
      record.summary = recon->summary;
      WriteMesh(frames_dir / record.mesh_file, recon->mesh);
    } else {
      record.status = ReconFrameStatus::kFailed;
      FOOTSCAN_LOG_WARN("recon", "frameset {} failed: {}", record.frameset, record.error);
    }
    record.seconds = SecondsSince(work->start);
    WriteJsonFileAtomic(frames_dir / (stem + ".json"), record.ToJson());
    return work;
  };
  const auto collect = [&](std::shared_ptr<FrameWork> work) {
    done.push_back(std::move(work->record));
    progress.Advance();
  };
  tbb::parallel_pipeline(
      static_cast<size_t>(frames_in_flight),
      tbb::make_filter<void, std::shared_ptr<FrameWork>>(tbb::filter_mode::serial_in_order, read) &
          tbb::make_filter<std::shared_ptr<FrameWork>, std::shared_ptr<FrameWork>>(
              tbb::filter_mode::parallel, reconstruct) &
          tbb::make_filter<std::shared_ptr<FrameWork>, void>(tbb::filter_mode::serial_out_of_order,
                                                             collect));
  return done;
}

}  // namespace

SessionReconSummary ReconstructSession(const std::filesystem::path& session_dir, const Rig& rig,
                                       const std::filesystem::path& out_dir,
                                       const SessionReconOptions& options,
                                       const std::string& calibration_source) {
  options.Check();
  const auto start = std::chrono::steady_clock::now();
  Expected<SessionReader> reader = SessionReader::Open(session_dir);
  if (!reader) {
    throw NotFound(fmt::format("cannot open session {}: {}", session_dir.string(),
                               reader.status().ToString()));
  }
  SessionReconSummary summary;
  summary.session = session_dir.string();
  summary.calibration = calibration_source;
  summary.backend = std::string(ReconBackendName(options.recon.backend));
  summary.num_session_framesets = reader->num_framesets();
  summary.frames.first = options.frames.first;
  summary.frames.end = std::min(options.frames.end, reader->num_framesets());
  if (summary.frames.first >= summary.frames.end) {
    throw InvalidArgument(fmt::format(
        "frames {}:{} select no frameset of {} (it has {}; indices start at 0)",
        options.frames.first, options.frames.end, session_dir.string(), reader->num_framesets()));
  }
  summary.frames_in_flight = options.frames_in_flight;
  summary.threads = NumThreads();

  const std::vector<bool> calibrated = CalibratedSlots(*reader, rig);
  for (size_t slot = 0; slot < calibrated.size(); ++slot) {
    if (!calibrated[slot] && options.skip_uncalibrated_cameras) {
      summary.skipped_cameras.push_back(reader->cameras()[slot].id);
    }
  }

  const std::filesystem::path frames_dir = out_dir / "frames";
  std::filesystem::create_directories(frames_dir);
  const OutputLock lock(out_dir);
  RemoveStaleTemporaries(frames_dir);

  std::vector<size_t> pending;
  for (size_t index = summary.frames.first; index < summary.frames.end; ++index) {
    const frameset_id_t id = reader->frameset_entry(index).id;
    if (std::optional<ReconFrameRecord> record = FinishedRecord(frames_dir, id, options.recon)) {
      summary.records.push_back(std::move(*record));
      ++summary.num_skipped;
    } else {
      pending.push_back(index);
    }
  }

  if (!pending.empty()) {
    const ReconPipeline pipeline(rig, options.recon);
    ProgressReporter progress("reconstruct", pending.size(), options.progress);
    std::vector<ReconFrameRecord> computed =
        RunFrames(*reader, pipeline, pending, calibrated, options.skip_uncalibrated_cameras,
                  frames_dir, options.frames_in_flight, progress);
    progress.Finish();
    summary.num_computed = computed.size();
    for (ReconFrameRecord& record : computed) {
      if (record.status == ReconFrameStatus::kOk) AddStageTimes(summary.stage_totals, record.summary);
      summary.records.push_back(std::move(record));
    }
  }
  std::sort(summary.records.begin(), summary.records.end(),
            [](const ReconFrameRecord& a, const ReconFrameRecord& b) { return a.index < b.index; });
  for (const ReconFrameRecord& record : summary.records) {
    ++(record.status == ReconFrameStatus::kOk ? summary.num_ok : summary.num_failed);
  }
  summary.seconds = SecondsSince(start);
  WriteJsonFileAtomic(out_dir / "summary.json", summary.ToJson());
  return summary;
}

}  // namespace footscan
