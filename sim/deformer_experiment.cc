#include "sim/deformer_experiment.h"

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <functional>
#include <mutex>
#include <optional>

#include "core/error.h"
#include "core/logging.h"
#include "core/parallel.h"
#include "sim/contact_deformation.h"

namespace footscan {

namespace {

using Clock = std::chrono::steady_clock;
double Since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

// The truth and the scan of one frame of a sequence.
struct SimFrame {
  double time_s = 0;
  VertexMatrix fine_vertices;          // true surface (world)
  std::vector<uint8_t> fine_contact, coarse_contact;
  SimulatedScan scan;
};

SimFrame SimulateFrame(const Subject& subject, const ExperimentSequence& sequence, int k,
                       const SimulatedScanOptions& scan_options) {
  SimFrame out;
  out.time_s = k * sequence.frame_stride / sequence.motion.frame_rate_hz;
  MotionFrame motion = EvaluateMotion(sequence.motion, out.time_s);
  const bool lifted = sequence.lifted_every >= 2 && k % sequence.lifted_every == sequence.lifted_every - 1;
  if (lifted) motion.load_fraction = 0.0;
  const FootFrame frame = SimulateFootFrame(subject, motion);
  out.fine_vertices = frame.deformation.fine_vertices;
  out.fine_contact = frame.deformation.fine_contact;
  out.coarse_contact = frame.deformation.coarse_contact;
  if (lifted) {  // off the glass: nothing pressed, nothing in contact
    out.fine_vertices = frame.fine_rigid;
    out.fine_vertices.col(2).array() += sequence.lift_m;
    std::fill(out.fine_contact.begin(), out.fine_contact.end(), 0);
    std::fill(out.coarse_contact.begin(), out.coarse_contact.end(), 0);
  }
  SimulatedScanOptions scan = scan_options;
  scan.seed = scan_options.seed * 1000003u + static_cast<uint64_t>(k) * 7919u + sequence.motion.seed;
  out.scan = MakeSimulatedScan(out.fine_vertices, subject.subdivision->fine_faces, scan);
  return out;
}

// Tracks a sequence as FitSequence does (first frame: initialisation and shape; then the pose
// from the previous frame with the shape fixed) and calls `visit` per frame.
void TrackSequence(const ExperimentSequence& sequence, const DeformerExperimentOptions& options,
                   const FootFitter& first, const FootFitter& tracking,
                   const std::function<void(const SimFrame&, const PreparedScan&, const FrameFit&)>& visit) {
  const Subject subject = MakeSubject(sequence.subject);
  std::optional<FootFitParams> previous;
  for (int k = 0; k < sequence.num_frames; ++k) {
    const SimFrame frame = SimulateFrame(subject, sequence, k, options.scan);
    const FootFitter& fitter = previous ? tracking : first;
    const PreparedScan scan = PrepareScan(frame.scan.vertices, frame.scan.faces, fitter.options());
    const FrameFit fit = previous ? tracking.Fit(scan, *previous, &*previous)
                                  : first.Fit(scan, first.Initialize(scan));
    visit(frame, scan, fit);
    previous = fit.params;
  }
}

std::shared_ptr<const SuprModel> SideModel(FootSide side) {
  static const std::shared_ptr<const SuprModel> left =
      std::make_shared<const SuprModel>(MirrorFootModel(*DefaultRightFootModel()));
  return side == FootSide::kLeft ? left : DefaultRightFootModel();
}

ExperimentSequence Sequence(FootSide side, uint64_t subject_seed, MotionType type,
                            uint64_t motion_seed, int frames, int stride) {
  ExperimentSequence s;
  s.subject.side = side;
  s.subject.seed = subject_seed;
  s.motion.type = type;
  s.motion.seed = motion_seed;
  s.num_frames = frames;
  s.frame_stride = stride;
  return s;
}

}  // namespace

std::string ExperimentSequence::name() const {
  return fmt::format("{}-seed{}/{}-seed{}", FootSideName(subject.side), subject.seed,
                     MotionTypeName(motion.type), motion.seed);
}

DeformerExperimentOptions::DeformerExperimentOptions() {
  first_frame.num_betas = -1;  // all: docs/fitting.md (the loaded heel's width needs them)
  first_frame.max_outer_iterations = 10;
  first_frame.max_solver_iterations = 10;
  tracking.num_betas = -1;
  tracking.max_outer_iterations = 4;
  tracking.max_solver_iterations = 6;
  tracking.fit_shape = false;
  training.threads = 0;
}

DeformerExperimentOptions DeformerExperimentOptions::Default() {
  DeformerExperimentOptions o;
  const std::vector<MotionType> motions = {MotionType::kRocking, MotionType::kHeelRaise,
                                           MotionType::kToeCurl, MotionType::kQuietStanding,
                                           MotionType::kAnkleFlexion};
  for (uint64_t s = 1; s <= 8; ++s) {
    for (size_t m = 0; m < motions.size(); ++m) {
      ExperimentSequence seq = Sequence(s % 2 ? FootSide::kRight : FootSide::kLeft, s, motions[m],
                                        10 * s + m, 30, 4);
      seq.lifted_every = 10;
      o.train.push_back(seq);
    }
  }
  // Test: other subjects; other motions (seeds, periods, amplitudes, loads).
  const uint64_t test_subjects[] = {101, 102, 103};
  for (uint64_t s : test_subjects) {
    const FootSide side = s % 2 ? FootSide::kRight : FootSide::kLeft;
    ExperimentSequence rocking = Sequence(side, s, MotionType::kRocking, 500 + s, 24, 5);
    rocking.motion.period_s = 1.7;
    rocking.motion.load_fraction = 0.6;
    rocking.lifted_every = 8;
    ExperimentSequence raise = Sequence(side, s, MotionType::kHeelRaise, 600 + s, 24, 5);
    raise.motion.heel_raise_rad = 0.24;
    raise.motion.period_s = 1.6;
    ExperimentSequence curl = Sequence(side, s, MotionType::kToeCurl, 700 + s, 24, 5);
    curl.motion.toe_amplitude_rad = 0.28;
    curl.motion.load_fraction = 0.45;
    o.test.insert(o.test.end(), {rocking, raise, curl});
  }
  o.heatmap_sequence = o.test[0].name();
  return o;
}

DeformerExperimentOptions DeformerExperimentOptions::Small() {
  DeformerExperimentOptions o;
  const MotionType motions[] = {MotionType::kRocking, MotionType::kHeelRaise, MotionType::kToeCurl};
  for (uint64_t s = 1; s <= 3; ++s) {
    for (int m = 0; m < 3; ++m) {
      ExperimentSequence seq = Sequence(s % 2 ? FootSide::kRight : FootSide::kLeft, s, motions[m],
                                        10 * s + static_cast<uint64_t>(m), 8, 15);
      seq.lifted_every = 4;
      o.train.push_back(seq);
    }
  }
  ExperimentSequence rocking = Sequence(FootSide::kRight, 101, MotionType::kRocking, 501, 6, 20);
  rocking.motion.period_s = 1.7;
  rocking.lifted_every = 3;
  ExperimentSequence raise = Sequence(FootSide::kLeft, 102, MotionType::kHeelRaise, 602, 6, 20);
  raise.motion.heel_raise_rad = 0.24;
  o.test = {rocking, raise};
  o.heatmap_sequence = rocking.name();
  return o;
}

DeformerDataset BuildSimulatedDeformerDataset(const std::vector<ExperimentSequence>& sequences,
                                              const DeformerExperimentOptions& options,
                                              DeformerDatasetSummary* summary,
                                              ProgressReporter* progress) {
  if (sequences.empty()) throw InvalidArgument("BuildSimulatedDeformerDataset: no sequences");
  const auto t0 = Clock::now();
  std::vector<std::vector<DeformerSample>> samples(sequences.size());
  std::mutex mutex;
  ParallelFor(0, sequences.size(), [&](size_t i) {
    const ExperimentSequence& sequence = sequences[i];
    const auto model = SideModel(sequence.subject.side);
    const FootFitter first(model, options.first_frame), tracking(model, options.tracking);
    TrackSequence(sequence, options, first, tracking,
                  [&](const SimFrame&, const PreparedScan& scan, const FrameFit& fit) {
                    samples[i].push_back(MakeDeformerSample(tracking, sequence.subject.side == FootSide::kLeft,
                                                            scan, fit.params, fit.contact, options.targets));
                    std::lock_guard lock(mutex);
                    if (progress != nullptr) progress->Advance();
                  });
  });
  DeformerDatasetBuilder builder(*DefaultRightFootModel(), options.targets.num_shape);
  DeformerDatasetSummary sum;
  sum.num_runs = static_cast<int>(sequences.size());
  for (size_t i = 0; i < sequences.size(); ++i) {
    for (const DeformerSample& sample : samples[i]) {
      builder.Add(sequences[i].name(), sample);
      sum.mean_scan_rms_before_m += sample.registration.scan_rms_before_m;
      sum.mean_scan_rms_after_m += sample.registration.scan_rms_after_m;
      const Eigen::VectorXd norms = sample.rest_offsets.rowwise().norm();
      sum.mean_offset_m += norms.mean();
      sum.max_offset_m = std::max(sum.max_offset_m, norms.maxCoeff());
    }
  }
  sum.num_samples = sum.num_frames = builder.num_samples();
  if (sum.num_samples > 0) {
    sum.mean_scan_rms_before_m /= sum.num_samples;
    sum.mean_scan_rms_after_m /= sum.num_samples;
    sum.mean_offset_m /= sum.num_samples;
  }
  sum.seconds = Since(t0);
  if (summary != nullptr) *summary = sum;
  return builder.Build();
}

DeformerEvaluation EvaluateDeformer(std::shared_ptr<const DeformerNetwork> network,
                                    const std::vector<ExperimentSequence>& sequences,
                                    const DeformerExperimentOptions& options,
                                    ProgressReporter* progress) {
  if (!network) throw InvalidArgument("EvaluateDeformer: no network");
  const auto t0 = Clock::now();
  std::vector<std::vector<DeformerFrameResult>> results(sequences.size());
  std::vector<std::vector<HeatmapPanel>> panels(sequences.size());
  std::mutex mutex;
  ParallelFor(0, sequences.size(), [&](size_t i) {
    const ExperimentSequence& sequence = sequences[i];
    const auto model = SideModel(sequence.subject.side);
    const DeformerStage stage{network, sequence.subject.side == FootSide::kLeft};
    const FootFitter first(model, options.first_frame, stage);
    const FootFitter tracking(model, options.tracking, stage);
    const bool heat = sequence.name() == options.heatmap_sequence;
    const Subject subject = MakeSubject(sequence.subject);
    const FaceMatrix& faces = subject.subdivision->fine_faces;
    TrackSequence(sequence, options, first, tracking,
                  [&](const SimFrame& frame, const PreparedScan&, const FrameFit& fit) {
      DeformerFrameResult r;
      r.sequence = sequence.name();
      r.time_s = frame.time_s;
      r.truth_contact = std::any_of(frame.fine_contact.begin(), frame.fine_contact.end(),
                                    [](uint8_t c) { return c != 0; });
      r.deformer = MeasureSurfaceError(fit.surface_vertices, frame.fine_vertices, faces, frame.fine_contact);
      r.linear = MeasureSurfaceError(fit.linear->surface_vertices, frame.fine_vertices, faces,
                                     frame.fine_contact);
      r.deformer_iou = ContactIoU(fit.contact, frame.coarse_contact);
      r.linear_iou = ContactIoU(fit.linear->contact, frame.coarse_contact);
      r.max_offset_m =
          fit.rest_offsets.rows() > 0 ? fit.rest_offsets.rowwise().norm().maxCoeff() : 0.0;
      r.accepted = fit.deformer_accepted;
      if (heat) {
        HeatmapPanel panel;
        panel.rigid = tracking.surface().Apply(FootWorldVertices(tracking.evaluator(), fit.params));
        panel.deformed = fit.surface_vertices;
        Eigen::VectorXd c(static_cast<Eigen::Index>(fit.contact.size()));
        for (size_t v = 0; v < fit.contact.size(); ++v) c[static_cast<Eigen::Index>(v)] = fit.contact[v];
        const Eigen::VectorXd fine = tracking.surface().fine_from_coarse * c;
        for (Eigen::Index v = 0; v < fine.size(); ++v) panel.contact.push_back(fine[v] >= 0.5);
        panel.caption = fmt::format("t = {:.2f} s", frame.time_s);
        panels[i].push_back(std::move(panel));
      }
      results[i].push_back(r);
      std::lock_guard lock(mutex);
      if (progress != nullptr) progress->Advance();
    });
  });
  DeformerEvaluation eval;
  int contact_frames = 0;
  eval.no_contact_max_increase_m = -1e9;
  eval.linear.min_contact_iou = eval.deformer.min_contact_iou = 1.0;
  for (size_t i = 0; i < sequences.size(); ++i) {
    for (const DeformerFrameResult& r : results[i]) {
      eval.frames.push_back(r);
      for (auto [acc, e, iou] : {std::tuple{&eval.linear, &r.linear, r.linear_iou},
                                 std::tuple{&eval.deformer, &r.deformer, r.deformer_iou}}) {
        ++acc->num_frames;
        acc->mean_error_m += e->mean_m;
        acc->p95_error_m += e->p95_m;
        acc->mean_contact_iou += iou;
        acc->min_contact_iou = std::min(acc->min_contact_iou, iou);
        if (r.truth_contact) {
          acc->contact_mean_error_m += e->contact_mean_m;
          acc->contact_p95_error_m += e->contact_p95_m;
        }
      }
      contact_frames += r.truth_contact ? 1 : 0;
      eval.num_rejected += r.accepted ? 0 : 1;
      eval.num_rejected_contact += !r.accepted && r.truth_contact ? 1 : 0;
      if (!r.truth_contact) {
        ++eval.num_no_contact_frames;
        eval.no_contact_max_increase_m =
            std::max(eval.no_contact_max_increase_m, r.deformer.mean_m - r.linear.mean_m);
      }
    }
    for (HeatmapPanel& p : panels[i]) eval.panels.push_back(std::move(p));
  }
  for (FitAccuracy* acc : {&eval.linear, &eval.deformer}) {
    const double n = std::max(1, acc->num_frames);
    acc->mean_error_m /= n;
    acc->p95_error_m /= n;
    acc->mean_contact_iou /= n;
    acc->contact_mean_error_m /= std::max(1, contact_frames);
    acc->contact_p95_error_m /= std::max(1, contact_frames);
  }
  if (eval.num_no_contact_frames == 0) eval.no_contact_max_increase_m = 0.0;
  eval.contact_error_reduction =
      eval.linear.contact_mean_error_m > 0
          ? 1.0 - eval.deformer.contact_mean_error_m / eval.linear.contact_mean_error_m
          : 0.0;
  eval.seconds = Since(t0);
  return eval;
}

nlohmann::json DeformerEvaluation::ToJson() const {
  nlohmann::json frames_json = nlohmann::json::array();
  for (const DeformerFrameResult& r : frames) {
    frames_json.push_back({{"sequence", r.sequence},
                           {"time_s", r.time_s},
                           {"truth_contact", r.truth_contact},
                           {"linear_mean_error_mm", r.linear.mean_m * 1e3},
                           {"deformer_mean_error_mm", r.deformer.mean_m * 1e3},
                           {"linear_contact_mean_error_mm", r.linear.contact_mean_m * 1e3},
                           {"deformer_contact_mean_error_mm", r.deformer.contact_mean_m * 1e3},
                           {"linear_contact_iou", r.linear_iou},
                           {"deformer_contact_iou", r.deformer_iou},
                           {"max_offset_mm", r.max_offset_m * 1e3},
                           {"accepted", r.accepted}});
  }
  return {{"linear", linear.ToJson()},
          {"deformer", deformer.ToJson()},
          {"contact_error_reduction", contact_error_reduction},
          {"no_contact_frames", num_no_contact_frames},
          {"no_contact_max_increase_mm", no_contact_max_increase_m * 1e3},
          {"rejected_frames", num_rejected},
          {"rejected_contact_frames", num_rejected_contact},
          {"seconds", seconds},
          {"frames", frames_json}};
}

std::string DeformerEvaluation::Table() const {
  return fmt::format(
      "{} test frames ({} without contact), {:.1f} s\n"
      "                              linear  deformer\n"
      "vertex error, mean          {:8.3f}  {:8.3f} mm\n"
      "vertex error, p95           {:8.3f}  {:8.3f} mm\n"
      "contact region, mean        {:8.3f}  {:8.3f} mm  ({:.0f} % less)\n"
      "contact IoU, mean           {:8.3f}  {:8.3f}\n"
      "frames without contact: largest increase with the network {:+.3f} mm\n"
      "network refits rejected (linear fit kept): {} frames, {} with contact\n",
      frames.size(), num_no_contact_frames, seconds, linear.mean_error_m * 1e3,
      deformer.mean_error_m * 1e3, linear.p95_error_m * 1e3, deformer.p95_error_m * 1e3,
      linear.contact_mean_error_m * 1e3, deformer.contact_mean_error_m * 1e3,
      100 * contact_error_reduction, linear.mean_contact_iou, deformer.mean_contact_iou,
      no_contact_max_increase_m * 1e3, num_rejected, num_rejected_contact);
}

nlohmann::json DeformerExperimentResult::ToJson() const {
  return {{"dataset", dataset.ToJson()}, {"training", training.ToJson()},
          {"evaluation", evaluation.ToJson()}};
}

DeformerExperimentResult RunDeformerExperiment(const DeformerExperimentOptions& options,
                                               bool progress) {
  const auto mode = progress ? ProgressReporter::Mode::kAuto : ProgressReporter::Mode::kNever;
  DeformerExperimentResult result;
  size_t train_frames = 0, test_frames = 0;
  for (const auto& s : options.train) train_frames += static_cast<size_t>(s.num_frames);
  for (const auto& s : options.test) test_frames += static_cast<size_t>(s.num_frames);
  ProgressReporter build("targets", train_frames, mode);
  const DeformerDataset dataset =
      BuildSimulatedDeformerDataset(options.train, options, &result.dataset, &build);
  build.Finish();
  auto network = std::make_shared<DeformerNetwork>(dataset.layout, options.architecture,
                                                   options.network_seed);
  ProgressReporter train("train", static_cast<size_t>(options.training.max_epochs), mode);
  result.training = TrainDeformer(dataset, options.training, *network, &train);
  train.Finish();
  result.network = network;
  ProgressReporter test("test", test_frames, mode);
  result.evaluation = EvaluateDeformer(network, options.test, options, &test);
  test.Finish();
  return result;
}

}  // namespace footscan
