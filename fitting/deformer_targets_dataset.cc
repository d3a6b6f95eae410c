// The deformer's training set from fit runs on disk (deformer_targets.h, BuildDeformerDataset).
#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <map>
#include <optional>

#include "core/error.h"
#include "core/json_io.h"
#include "core/logging.h"
#include "core/parallel.h"
#include "fitting/deformer_targets.h"
#include "fitting/fit_sequence.h"
#include "fitting/foot_model_builder.h"

namespace footscan {

DeformerDatasetBuilder::DeformerDatasetBuilder(const SuprModel& right_model, int num_shape) {
  layout_.num_joints = right_model.num_joints();
  layout_.num_shape = num_shape;
  layout_.num_vertices = right_model.num_vertices();
  DeformerArchitecture tiny;  // PackInput does not depend on the layers
  tiny.encoder_widths = {1};
  tiny.latent_size = 1;
  tiny.decoder_widths = {1};
  packer_ = std::make_unique<DeformerNetwork>(layout_, tiny, 1);
}

void DeformerDatasetBuilder::Add(const std::string& group, const DeformerSample& sample) {
  if (sample.rest_offsets.rows() != layout_.num_vertices) {
    throw InvalidArgument(fmt::format("DeformerDatasetBuilder: {} offsets for {} vertices",
                                      sample.rest_offsets.rows(), layout_.num_vertices));
  }
  std::vector<float> input(static_cast<size_t>(layout_.input_size()));
  packer_->PackInput(std::span<const double>(sample.pose.data(), static_cast<size_t>(sample.pose.size())),
                     std::span<const double>(sample.betas.data(), static_cast<size_t>(sample.betas.size())),
                     std::span<const uint8_t>(sample.contact), input.data());
  std::vector<float> target(static_cast<size_t>(layout_.output_size()));
  for (int v = 0; v < layout_.num_vertices; ++v) {
    for (int c = 0; c < 3; ++c) target[static_cast<size_t>(3 * v + c)] = static_cast<float>(sample.rest_offsets(v, c));
  }
  const auto it = std::find(group_names_.begin(), group_names_.end(), group);
  groups_.push_back(static_cast<int>(it - group_names_.begin()));
  if (it == group_names_.end()) group_names_.push_back(group);
  inputs_.push_back(std::move(input));
  targets_.push_back(std::move(target));
}

DeformerDataset DeformerDatasetBuilder::Build() const {
  DeformerDataset out;
  out.layout = layout_;
  const Eigen::Index n = static_cast<Eigen::Index>(inputs_.size());
  out.inputs.resize(layout_.input_size(), n);
  out.targets.resize(layout_.output_size(), n);
  for (Eigen::Index i = 0; i < n; ++i) {
    out.inputs.col(i) = Eigen::Map<const Eigen::VectorXf>(inputs_[i].data(), layout_.input_size());
    out.targets.col(i) = Eigen::Map<const Eigen::VectorXf>(targets_[i].data(), layout_.output_size());
  }
  out.groups = groups_;
  out.group_names = group_names_;
  return out;
}

nlohmann::json DeformerDatasetSummary::ToJson() const {
  return {{"num_runs", num_runs},
          {"num_frames", num_frames},
          {"num_samples", num_samples},
          {"num_skipped", num_skipped},
          {"mean_scan_rms_before_mm", mean_scan_rms_before_m * 1e3},
          {"mean_scan_rms_after_mm", mean_scan_rms_after_m * 1e3},
          {"mean_offset_mm", mean_offset_m * 1e3},
          {"max_offset_mm", max_offset_m * 1e3},
          {"seconds", seconds},
          {"notes", notes}};
}

namespace {

// The reconstruction folder named in a fit's info: as written, else relative to the fit.
std::filesystem::path ReconFolder(const JsonReader& root, const std::filesystem::path& fit_dir) {
  const JsonReader info = root.Object("info");
  const std::filesystem::path recon = info.Get<std::string>("recon");
  if (std::filesystem::exists(recon) || recon.is_absolute()) return recon;
  const std::filesystem::path beside = fit_dir / recon;
  return std::filesystem::exists(beside) ? beside : recon;
}

}  // namespace

DeformerDataset BuildDeformerDataset(const std::vector<std::filesystem::path>& fit_dirs,
                                     std::shared_ptr<const SuprModel> right_model,
                                     const DeformerTargetOptions& options,
                                     DeformerDatasetSummary* summary) {
  options.Check();
  if (!right_model) throw InvalidArgument("BuildDeformerDataset: no model");
  if (fit_dirs.empty()) throw InvalidArgument("BuildDeformerDataset: no fit runs");
  const auto t0 = std::chrono::steady_clock::now();
  DeformerDatasetSummary local;
  DeformerDatasetSummary& sum = summary != nullptr ? *summary : local;
  sum = DeformerDatasetSummary();
  DeformerDatasetBuilder builder(*right_model, options.num_shape);
  double rms_before = 0, rms_after = 0, offset = 0;
  for (const std::filesystem::path& fit_dir : fit_dirs) {
    const std::filesystem::path fit_file = fit_dir / "fit.json";
    const nlohmann::json json = ReadJsonFile(fit_file);
    const JsonReader root(json, fit_file.string());
    if (root.Get<std::string>("format") != kFitFormat) {
      root.Fail("format", "expected \"" + std::string(kFitFormat) + "\"");
    }
    const std::string side = root.Get<std::string>("side");
    if (side != "right" && side != "left") root.Fail("side", "expected \"right\" or \"left\"");
    const SequenceInput recon = ReconFrames(ReconFolder(root, fit_dir));
    std::map<frameset_id_t, size_t> scan_index;
    for (size_t i = 0; i < recon.framesets.size(); ++i) scan_index[recon.framesets[i]] = i;
    auto model = side == "right" ? right_model
                                 : std::make_shared<const SuprModel>(MirrorFootModel(*right_model));
    const FootFitter fitter(model, options.fit);
    std::vector<FrameFitRecord> records;
    for (const JsonReader& frame : root.Array("frames")) {
      ++sum.num_frames;
      if (frame.Get<std::string>("status") != "ok") {
        ++sum.num_skipped;
        continue;
      }
      FrameFitRecord record = ReadFrameRecord(fit_dir / frame.Get<std::string>("file"));
      if (!scan_index.count(record.frameset)) {
        ++sum.num_skipped;
        sum.notes.push_back(fmt::format("{}: frameset {} has no scan in the reconstruction",
                                        fit_dir.string(), record.frameset));
        continue;
      }
      records.push_back(std::move(record));
    }
    // Samples in parallel, added in frame order (deterministic).
    std::vector<std::optional<DeformerSample>> samples(records.size());
    std::vector<std::string> errors(records.size());
    ParallelFor(0, records.size(), [&](size_t i) {
      const FrameFitRecord& record = records[i];
      const FootFitParams& params = record.linear ? record.linear->params : record.params;
      const std::vector<uint8_t>& contact = record.linear ? record.linear->contact : record.contact;
      try {
        const TriMesh mesh = recon.load(scan_index.at(record.frameset));
        const PreparedScan scan = PrepareScan(MeshVertices(mesh), MeshFaces(mesh), options.fit);
        samples[i] = MakeDeformerSample(fitter, side == "left", scan, params, contact, options);
      } catch (const Error& e) {
        errors[i] = e.what();
      }
    });
    // One group per run, named by its path (runs are often all called `fit`).
    std::string group = fit_dir.lexically_normal().generic_string();
    while (group.size() > 1 && group.back() == '/') group.pop_back();
    for (size_t i = 0; i < records.size(); ++i) {
      if (!samples[i]) {
        ++sum.num_skipped;
        sum.notes.push_back(fmt::format("{}: frameset {}: {}", fit_dir.string(),
                                        records[i].frameset, errors[i]));
        continue;
      }
      builder.Add(group, *samples[i]);
      rms_before += samples[i]->registration.scan_rms_before_m;
      rms_after += samples[i]->registration.scan_rms_after_m;
      const Eigen::VectorXd norms = samples[i]->rest_offsets.rowwise().norm();
      offset += norms.mean();
      sum.max_offset_m = std::max(sum.max_offset_m, norms.maxCoeff());
    }
    ++sum.num_runs;
  }
  sum.num_samples = builder.num_samples();
  if (sum.num_samples == 0) {
    throw InvalidArgument("BuildDeformerDataset: no fitted frame in " +
                          std::to_string(fit_dirs.size()) + " fit run(s) gave a sample" +
                          (sum.notes.empty() ? std::string() : " (first: " + sum.notes[0] + ")"));
  }
  sum.mean_scan_rms_before_m = rms_before / sum.num_samples;
  sum.mean_scan_rms_after_m = rms_after / sum.num_samples;
  sum.mean_offset_m = offset / sum.num_samples;
  sum.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  FOOTSCAN_LOG_INFO("fitting", "deformer dataset: {} samples from {} runs ({} skipped)",
                    sum.num_samples, sum.num_runs, sum.num_skipped);
  return builder.Build();
}

}  // namespace footscan
