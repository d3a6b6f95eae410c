// `footscan session info|verify|recover|export DIR`: inspect, check, repair and export
// recorded sessions (capture/session_reader.h, capture/session_tools.h).
#include <fmt/format.h>

#include <iostream>

#include "capture/session_reader.h"
#include "capture/session_tools.h"
#include "core/error.h"
#include "tools/command_registry.h"

namespace footscan {
namespace {

// Capture returns Status; the CLI turns failures into footscan::Error (exit code 1).
[[noreturn]] void Throw(const Status& status) {
  switch (status.code()) {
    case StatusCode::kNotFound: throw NotFound(status.message());
    case StatusCode::kInvalidArgument: throw InvalidArgument(status.message());
    case StatusCode::kFailedPrecondition: throw FailedPrecondition(status.message());
    default: throw IoError(status.ToString());
  }
}

template <typename T>
T Check(Expected<T> value) {
  if (!value) Throw(value.status());
  return std::move(*value);
}

nlohmann::json Problems(const std::vector<SegmentProblem>& problems) {
  nlohmann::json list = nlohmann::json::array();
  for (const SegmentProblem& p : problems) {
    list.push_back({{"file", p.file}, {"offset", p.offset}, {"length", p.length}, {"what", p.what}});
  }
  return list;
}

void Info(const std::string& folder, const GlobalOptions& global) {
  SessionReader session = Check(SessionReader::Open(folder));
  const SessionManifest& m = session.manifest();
  const double duration = session.num_framesets() > 1
                              ? session.FramesetTime(session.num_framesets() - 1) : 0.0;
  if (global.json) {
    nlohmann::json doc = ManifestToJson(m);
    doc["duration_s"] = duration;
    doc["index_rebuilt"] = session.index_rebuilt();
    std::cout << doc.dump(2) << "\n";
    return;
  }
  std::cout << fmt::format("session {} ({}, stopped by {})\n", folder, m.state, m.stop_reason);
  std::cout << fmt::format("  {} framesets over {:.2f} s, {} complete, grouped by {}{}\n",
                           m.framesets, duration, m.complete_framesets, m.grouping_used,
                           session.index_rebuilt() ? " (index rebuilt by scanning)" : "");
  for (size_t slot = 0; slot < session.num_cameras(); ++slot) {
    const ManifestCamera& c = m.cameras[slot];
    uint64_t bytes = 0;
    for (const SegmentInfo& s : c.segments) bytes += s.bytes;
    std::cout << fmt::format("  {:<14} id {:<3} {:<18} {:>7} frames  {:>9.1f} MB  gaps {}  "
                             "queue drops {}{}\n",
                             c.name, c.id, session.cameras()[slot].uri, c.frames,
                             static_cast<double>(bytes) / 1e6, c.sequence_gaps, c.queue_drops,
                             c.error.empty() ? "" : "  error: " + c.error);
  }
}

void Verify(const std::string& folder, const GlobalOptions& global) {
  const VerifyReport report = Check(VerifySession(folder));
  if (global.json) {
    std::cout << nlohmann::json{{"ok", report.ok()}, {"frames_checked", report.frames_checked},
                                {"bytes_checked", report.bytes_checked},
                                {"problems", Problems(report.problems)}}.dump(2)
              << "\n";
  } else {
    std::cout << fmt::format("{}: {} frames ({:.1f} MB) checked, {} problems\n", folder,
                             report.frames_checked, static_cast<double>(report.bytes_checked) / 1e6,
                             report.problems.size());
    for (const SegmentProblem& p : report.problems) std::cout << "  " << p.ToString() << "\n";
  }
  if (!report.ok()) {
    throw Error(fmt::format("{}: {} damaged records or mismatches (listed above)", folder,
                            report.problems.size()));
  }
}

void Recover(const std::string& folder, bool force, const GlobalOptions& global) {
  const RecoverReport report = Check(RecoverSession(folder, force));
  if (global.json) {
    std::cout << nlohmann::json{{"was_complete", report.was_complete}, {"frames", report.frames},
                                {"framesets", report.framesets},
                                {"complete_framesets", report.complete_framesets},
                                {"bytes_trimmed", report.bytes_trimmed},
                                {"damaged", Problems(report.damaged)},
                                {"trimmed", Problems(report.trimmed)}}.dump(2)
              << "\n";
    return;
  }
  if (report.was_complete && !force) {
    std::cout << folder << " is complete; nothing to recover (--force rebuilds index and manifest)\n";
    return;
  }
  uint64_t frames = 0;
  for (uint64_t n : report.frames) frames += n;
  std::cout << fmt::format("{}: recovered {} frames of {} cameras, {} framesets ({} complete); "
                           "trimmed {} bytes of frames in flight\n",
                           folder, frames, report.frames.size(), report.framesets,
                           report.complete_framesets, report.bytes_trimmed);
  for (const SegmentProblem& p : report.damaged) std::cout << "  damaged: " << p.ToString() << "\n";
}

void Export(const std::string& folder, ExportOptions options, const std::vector<double>& times,
            const GlobalOptions& global) {
  SessionReader session = Check(SessionReader::Open(folder));
  for (double t : times) options.framesets.push_back(Check(session.FindFrameset(t)));
  for (size_t i : options.framesets) {
    if (i >= session.num_framesets()) {
      throw InvalidArgument(fmt::format("--frameset {}: the session has {} framesets (0..{})", i,
                                        session.num_framesets(), session.num_framesets() - 1));
    }
  }
  const ExportSummary summary = Check(ExportFramesets(session, options));
  if (global.json) {
    std::cout << nlohmann::json{{"framesets", summary.framesets}, {"images", summary.images},
                                {"missing_frames", summary.missing_frames},
                                {"output", options.output.string()}}.dump(2)
              << "\n";
    return;
  }
  std::cout << fmt::format("wrote {} images of {} framesets to {}{}\n", summary.images,
                           summary.framesets, options.output.string(),
                           summary.missing_frames > 0
                               ? fmt::format(" ({} frames were dropped at recording)",
                                             summary.missing_frames)
                               : "");
}

void SetupSession(CLI::App& app, const GlobalOptions& global) {
  CLI::App* session = app.add_subcommand("session", "Inspect, verify, recover and export sessions");
  session->require_subcommand(1);

  auto folder = std::make_shared<std::string>();
  CLI::App* info = session->add_subcommand("info", "Cameras, frames, framesets and drops");
  info->add_option("DIR", *folder, "Session folder")->required();
  info->callback([folder, &global] { Info(*folder, global); });

  CLI::App* verify = session->add_subcommand("verify", "Check every frame's checksums and the index");
  verify->add_option("DIR", *folder, "Session folder")->required();
  verify->callback([folder, &global] { Verify(*folder, global); });

  auto force = std::make_shared<bool>(false);
  CLI::App* recover = session->add_subcommand(
      "recover", "Rebuild index and manifest of a session whose recording was killed");
  recover->add_option("DIR", *folder, "Session folder")->required();
  recover->add_flag("--force", *force, "Rebuild even if the session has a manifest");
  recover->callback([folder, force, &global] { Recover(*folder, *force, global); });

  auto options = std::make_shared<ExportOptions>();
  auto output = std::make_shared<std::string>();
  auto times = std::make_shared<std::vector<double>>();
  CLI::App* exp = session->add_subcommand("export", "Write framesets as PNG/TIFF images");
  exp->add_option("DIR", *folder, "Session folder")->required();
  exp->add_option("-o,--output", *output, "Output folder")->required();
  exp->add_option("--frameset", options->framesets, "Frameset index (repeatable; default all)");
  exp->add_option("--time", *times, "Frameset nearest to this many seconds (repeatable)");
  exp->add_option("--format", options->image_format, "png or tiff")
      ->check(CLI::IsMember({"png", "tiff"}));
  exp->add_flag("--colmap", options->colmap,
                "COLMAP image folder: images/<camera>.png (+ image_list.txt)");
  exp->callback([folder, options, output, times, &global] {
    ExportOptions o = *options;
    o.output = *output;
    Export(*folder, o, *times, global);
  });
}

const bool kRegistered = RegisterCommand("session", &SetupSession);

}  // namespace
}  // namespace footscan
