#include "viewer/viewer_inputs.h"

#include <fmt/format.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <optional>
#include <vector>

#include "core/error.h"
#include "core/json_io.h"

namespace footscan {
namespace {

namespace fs = std::filesystem;

// The "format" of a JSON file, or nullopt when it is missing or not a JSON object.
std::optional<nlohmann::json> ReadIfFormat(const fs::path& file, std::string_view format) {
  std::error_code ec;
  if (!fs::is_regular_file(file, ec)) return std::nullopt;
  try {
    nlohmann::json doc = ReadJsonFile(file);
    if (doc.is_object() && doc.value("format", std::string()) == format) return doc;
  } catch (const Error&) {
  }
  return std::nullopt;
}

bool IsReconDir(const fs::path& dir) {
  if (ReadIfFormat(dir / "summary.json", "footscan-recon-summary")) return true;
  std::error_code ec;
  if (!fs::is_directory(dir / "frames", ec)) return false;
  for (const auto& entry : fs::directory_iterator(dir / "frames", ec)) {
    if (entry.path().extension() == ".json" &&
        ReadIfFormat(entry.path(), "footscan-recon-frame")) {
      return true;
    }
  }
  return false;
}

bool IsFitDir(const fs::path& dir) {
  return ReadIfFormat(dir / "fit.json", "footscan-fit").has_value();
}

bool IsTruthDir(const fs::path& dir) {
  return ReadIfFormat(dir / "truth.json", "footscan-sim-truth").has_value();
}

std::vector<fs::path> Subfolders(const fs::path& dir) {
  std::vector<fs::path> out;
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(dir, ec)) {
    if (entry.is_directory(ec)) out.push_back(entry.path());
  }
  std::sort(out.begin(), out.end());
  return out;
}

std::string RecordedString(const fs::path& file, const char* key_a, const char* key_b = nullptr) {
  const auto doc = ReadIfFormat(file, file.filename() == "fit.json" ? "footscan-fit"
                                                                     : "footscan-recon-summary");
  if (!doc) return "";
  const nlohmann::json* value = &*doc;
  for (const char* key : {key_a, key_b}) {
    if (key == nullptr) break;
    if (!value->is_object() || !value->contains(key)) return "";
    value = &(*value)[key];
  }
  return value->is_string() ? value->get<std::string>() : "";
}

void FindInFolder(const fs::path& folder, ViewerInputs& inputs) {
  const bool need_recon = inputs.recon_dir.empty(), need_fit = inputs.fit_dir.empty();
  if (need_recon && IsReconDir(folder)) inputs.recon_dir = folder;
  if (need_fit && IsFitDir(folder)) inputs.fit_dir = folder;
  for (const fs::path& sub : Subfolders(folder)) {
    if (need_recon && inputs.recon_dir.empty() && IsReconDir(sub)) inputs.recon_dir = sub;
    if (need_fit && inputs.fit_dir.empty() && IsFitDir(sub)) inputs.fit_dir = sub;
    if (inputs.truth_dir.empty() && IsTruthDir(sub / "truth")) inputs.truth_dir = sub / "truth";
    if (inputs.truth_dir.empty() && IsTruthDir(sub)) inputs.truth_dir = sub;
  }
}

}  // namespace

fs::path ResolveRecordedPath(const std::string& recorded, const fs::path& base) {
  if (recorded.empty()) return {};
  std::error_code ec;
  const fs::path path(recorded);
  if (fs::exists(path, ec)) return path;
  if (path.is_absolute()) return {};
  for (fs::path dir = fs::absolute(base, ec); !dir.empty(); dir = dir.parent_path()) {
    if (fs::exists(dir / path, ec)) return dir / path;
    if (dir == dir.parent_path()) break;
  }
  return {};
}

ViewerInputs FindViewerInputs(const fs::path& folder, ViewerInputs inputs) {
  if (!folder.empty()) {
    std::error_code ec;
    if (!fs::is_directory(folder, ec)) {
      throw NotFound(fmt::format("{}: no such folder (expected a pipeline output folder, a "
                                 "reconstruction or a fit)", folder.string()));
    }
    FindInFolder(folder, inputs);
  }
  if (inputs.recon_dir.empty() && !inputs.fit_dir.empty()) {
    inputs.recon_dir = ResolveRecordedPath(
        RecordedString(inputs.fit_dir / "fit.json", "info", "recon"), inputs.fit_dir);
    if (!inputs.recon_dir.empty() && !IsReconDir(inputs.recon_dir)) inputs.recon_dir.clear();
  }
  if (inputs.recon_dir.empty() && inputs.fit_dir.empty()) {
    throw NotFound(fmt::format(
        "{}: found no reconstruction (a folder with summary.json of format "
        "footscan-recon-summary, from `footscan reconstruct`) and no fit (fit.json, from "
        "`footscan fit`) in it or its subfolders; pass --recon and/or --fit",
        folder.empty() ? std::string("(no folder)") : folder.string()));
  }
  const fs::path summary = inputs.recon_dir / "summary.json";
  if (inputs.truth_dir.empty() && !inputs.recon_dir.empty()) {
    const fs::path session =
        ResolveRecordedPath(RecordedString(summary, "session"), inputs.recon_dir);
    if (!session.empty() && IsTruthDir(session / "truth")) inputs.truth_dir = session / "truth";
  }
  if (inputs.rig_file.empty() && !inputs.recon_dir.empty()) {
    inputs.rig_file = ResolveRecordedPath(RecordedString(summary, "calibration"),
                                          inputs.recon_dir);
  }
  if (inputs.rig_file.empty() && !inputs.truth_dir.empty()) {
    std::error_code ec;
    if (fs::is_regular_file(inputs.truth_dir / "rig.json", ec)) {
      inputs.rig_file = inputs.truth_dir / "rig.json";
    }
  }
  inputs.Check();
  return inputs;
}

void ViewerInputs::Check() const {
  if (recon_dir.empty() && fit_dir.empty()) {
    throw InvalidArgument("ViewerInputs: neither a reconstruction nor a fit folder is set");
  }
  std::error_code ec;
  const auto need = [&](const fs::path& path, const char* what, bool directory) {
    if (path.empty()) return;
    const bool ok = directory ? fs::is_directory(path, ec) : fs::is_regular_file(path, ec);
    if (!ok) throw NotFound(fmt::format("{}: no such {} ({})", path.string(),
                                        directory ? "folder" : "file", what));
  };
  need(recon_dir, "the reconstruction", true);
  need(fit_dir, "the fit", true);
  need(rig_file, "the rig file", false);
  need(truth_dir, "the ground truth", true);
}

std::string ViewerInputs::Describe() const {
  const auto show = [](const fs::path& path) {
    return path.empty() ? std::string("(none)") : path.string();
  };
  return fmt::format("  reconstruction: {}\n  fit:            {}\n  rig:            {}\n"
                     "  ground truth:   {}\n",
                     show(recon_dir), show(fit_dir), show(rig_file), show(truth_dir));
}

}  // namespace footscan
