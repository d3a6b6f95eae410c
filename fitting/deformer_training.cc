#include "fitting/deformer_training.h"

#include "core/error.h"
#include "core/logging.h"
#include "core/options.h"
#include "core/parallel.h"
#include "fitting/deformer_internal.h"

#include <fmt/format.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numeric>
#include <random>
#include <set>

namespace footscan {

namespace {

using deformer_internal::Matrix;
using deformer_internal::MlpLayers;
using deformer_internal::MlpScratch;
using deformer_internal::Vector;

// Floors of the input standard deviation used for normalisation: a pose feature that hardly
// varies in the training data is not blown up (0.05 ~ a 0.1 rad rotation), nor a contact label
// that is rarely set (scaled by at most 1 / 0.2 = 5). Betas are in units of the population's
// standard deviation already (the shape space is unit-variance), so they are never magnified:
// one subject's per-session shape estimates differ by ~0.03, and with a floor of 0.05 another
// subject 2 away entered the network at 40 (the demo of session 4: 2.5x too large offsets).
constexpr float kPoseStdFloor = 0.05f;
constexpr float kShapeStdFloor = 1.0f;
constexpr float kContactStdFloor = 0.2f;
// An input whose training spread is below this fraction of its floor carries no learnable
// signal (one subject's betas, a joint that never moves): its first-layer weights are zeroed.
constexpr double kUninformativeFraction = 0.25;
// Columns per parallel chunk when evaluating the loss without gradients.
constexpr int kEvalChunk = 128;

// The training and validation columns, whole groups held out.
struct Split {
  std::vector<int> train;
  std::vector<int> validation;
  std::vector<std::string> validation_groups;
};

// "3 samples in 1 group ('a', ...)" for messages naming the dataset.
std::string DescribeDataset(const DeformerDataset& data, size_t num_groups) {
  std::string names;
  for (size_t g = 0; g < data.group_names.size() && g < 3; ++g) {
    names += (g == 0 ? "'" : ", '") + data.group_names[g] + "'";
  }
  if (data.group_names.size() > 3) names += ", ...";
  return fmt::format("{} samples in {} group(s) ({})", data.num_samples(), num_groups, names);
}

Split SplitByGroup(const DeformerDataset& data, const DeformerTrainOptions& options) {
  std::vector<int> group_ids(data.groups);
  std::sort(group_ids.begin(), group_ids.end());
  group_ids.erase(std::unique(group_ids.begin(), group_ids.end()), group_ids.end());
  Split split;
  if (options.validation_fraction <= 0.0) {
    if (!options.allow_no_validation) {
      throw InvalidArgument(fmt::format(
          "TrainDeformer: the dataset of {} would be trained without held-out samples "
          "(validation_fraction = 0): the training loss alone lets the network memorise it; set "
          "validation_fraction > 0 or allow_no_validation (footscan train-deformer "
          "--no-validation)",
          DescribeDataset(data, group_ids.size())));
    }
    split.train.resize(data.num_samples());
    std::iota(split.train.begin(), split.train.end(), 0);
    return split;
  }
  if (group_ids.size() < 2) {
    // One sequence: hold out its last frames, a contiguous block (neighbouring frames are
    // nearly identical, so a random subset would measure memorisation, not generalisation).
    const int n = data.num_samples();
    const int held = std::max(1, static_cast<int>(std::lround(options.validation_fraction * n)));
    if (n - held < 1) {
      throw InvalidArgument(fmt::format(
          "TrainDeformer: the dataset of {} is too small for a validation split (a training and "
          "a held-out sample at least); record more frames or allow_no_validation",
          DescribeDataset(data, group_ids.size())));
    }
    for (int i = 0; i < n; ++i) (i < n - held ? split.train : split.validation).push_back(i);
    split.validation_groups.push_back(
        fmt::format("{} (last {} of {} samples)", data.group_names[group_ids[0]], held, n));
    return split;
  }
  std::mt19937_64 rng(options.seed ^ 0x9e3779b97f4a7c15ull);
  std::shuffle(group_ids.begin(), group_ids.end(), rng);
  std::vector<int> group_size(data.group_names.size(), 0);
  for (int g : data.groups) ++group_size[g];
  const double wanted = options.validation_fraction * data.num_samples();
  std::set<int> held_out;
  int taken = 0;
  // Hold out groups until the fraction is reached, always keeping one for training.
  for (size_t k = 0; k + 1 < group_ids.size() && taken < wanted; ++k) {
    held_out.insert(group_ids[k]);
    taken += group_size[group_ids[k]];
  }
  for (int i = 0; i < data.num_samples(); ++i) {
    (held_out.count(data.groups[i]) ? split.validation : split.train).push_back(i);
  }
  for (int g : held_out) split.validation_groups.push_back(data.group_names[g]);
  return split;
}

float StdFloor(const DeformerLayout& layout, int input) {
  if (input >= layout.contact_offset()) return kContactStdFloor;
  return input >= layout.shape_offset() ? kShapeStdFloor : kPoseStdFloor;
}

// Standard deviation of every input over the training columns.
Eigen::VectorXd InputStd(const DeformerDataset& data, const std::vector<int>& columns,
                         Eigen::VectorXd* mean) {
  const int ni = data.layout.input_size();
  Eigen::VectorXd sum = Eigen::VectorXd::Zero(ni), sum_sq = Eigen::VectorXd::Zero(ni);
  for (int c : columns) {
    const Eigen::VectorXd x = data.inputs.col(c).cast<double>();
    sum += x;
    sum_sq += x.cwiseAbs2();
  }
  const double n = static_cast<double>(columns.size());
  *mean = sum / n;
  return (sum_sq / n - mean->cwiseAbs2()).cwiseMax(0.0).cwiseSqrt();
}

// Zeroes the first-layer weights of inputs that are constant, or nearly so (spread below
// kUninformativeFraction of the floor), over the training columns: they get no (or a
// negligible) gradient, so their random initial weights would stay and turn an unseen value of
// the input (another subject's betas) into noise in every prediction. Returns those inputs;
// their rows of the prepared training inputs are zeroed too, so the weights stay 0.
std::vector<int> ZeroUninformativeInputWeights(const DeformerDataset& data,
                                               const std::vector<int>& columns,
                                               DeformerNetwork& network) {
  Eigen::VectorXd mean;
  const Eigen::VectorXd std_dev = InputStd(data, columns, &mean);
  std::vector<int> zeroed;
  for (int i = 0; i < data.layout.input_size(); ++i) {
    const float first = data.inputs(i, columns[0]);
    bool constant = true;
    for (int c : columns) constant = constant && data.inputs(i, c) == first;
    if (constant || std_dev[i] < kUninformativeFraction * StdFloor(data.layout, i)) {
      network.layers()[0].weight.col(i).setZero();
      zeroed.push_back(i);
    }
  }
  return zeroed;
}

// Mean and floored standard deviation of the training inputs: scale = 1 / std.
void SetNormalization(const DeformerDataset& data, const std::vector<int>& columns,
                      DeformerNetwork& network) {
  Eigen::VectorXd mean;
  const Eigen::VectorXd std_dev = InputStd(data, columns, &mean);
  const int ni = data.layout.input_size();
  Eigen::VectorXf shift(ni), scale(ni);
  for (int i = 0; i < ni; ++i) {
    shift[i] = static_cast<float>(mean[i]);
    scale[i] = 1.0f / std::max(static_cast<float>(std_dev[i]), StdFloor(data.layout, i));
  }
  network.set_input_normalization(shift, scale);
}

// The samples of `columns` prepared for training: normalised inputs and targets in network
// output units (mm).
struct Prepared {
  Matrix<float> x;
  Matrix<float> t;
};

Prepared Prepare(const DeformerDataset& data, const std::vector<int>& columns,
                 const DeformerNetwork& network) {
  Prepared p;
  const Eigen::Index n = static_cast<Eigen::Index>(columns.size());
  p.x.resize(data.layout.input_size(), n);
  p.t.resize(data.layout.output_size(), n);
  const float to_units = 1.0f / network.output_scale_m();
  for (Eigen::Index k = 0; k < n; ++k) {
    p.x.col(k).array() = (data.inputs.col(columns[k]).array() - network.input_shift().array()) *
                         network.input_scale().array();
    p.t.col(k) = data.targets.col(columns[k]) * to_units;
  }
  return p;
}

MlpLayers<float> ToMlp(const DeformerNetwork& network) {
  MlpLayers<float> mlp;
  for (const DeformerLayer& layer : network.layers()) {
    mlp.weights.push_back(layer.weight);
    mlp.biases.push_back(layer.bias);
  }
  return mlp;
}

void FromMlp(const MlpLayers<float>& mlp, DeformerNetwork& network) {
  for (size_t l = 0; l < mlp.weights.size(); ++l) {
    network.layers()[l].weight = mlp.weights[l];
    network.layers()[l].bias = mlp.biases[l];
  }
}

// Per-vertex row mask (3V) and the number of deformable vertices.
Vector<float> RowMask(const DeformerNetwork& network, int* masked_vertices) {
  const Eigen::VectorXf& mask = network.mask();
  Vector<float> rows(3 * mask.size());
  *masked_vertices = 0;
  for (Eigen::Index v = 0; v < mask.size(); ++v) {
    rows.segment<3>(3 * v).setConstant(mask[v]);
    if (mask[v] > 0.0f) ++*masked_vertices;
  }
  return rows;
}

// Mean squared vertex error (network units^2) of the prepared samples, chunks in parallel,
// summed in chunk order.
double EvaluateLoss(const MlpLayers<float>& mlp, double slope, const Prepared& p,
                    const Vector<float>& row_mask, int masked_vertices) {
  const Eigen::Index n = p.x.cols();
  if (n == 0) return 0.0;
  const size_t num_chunks = static_cast<size_t>((n + kEvalChunk - 1) / kEvalChunk);
  std::vector<double> sums(num_chunks, 0.0);
  ParallelFor(0, num_chunks, [&](size_t c) {
    const Eigen::Index begin = static_cast<Eigen::Index>(c) * kEvalChunk;
    const Eigen::Index nc = std::min<Eigen::Index>(kEvalChunk, n - begin);
    const Matrix<float> x = p.x.middleCols(begin, nc);
    MlpScratch<float> scratch;
    deformer_internal::MlpForward(mlp, slope, x, scratch);
    sums[c] = deformer_internal::MaskedSquaredError<float>(
        scratch.outputs.back(), p.t.middleCols(begin, nc), row_mask, 1.0f, nullptr);
  });
  const double total = std::accumulate(sums.begin(), sums.end(), 0.0);
  return total / (static_cast<double>(n) * std::max(masked_vertices, 1));
}

// The minibatch size: options.batch_size, smaller (not below 8) when a small training split
// would otherwise give fewer than min_batches_per_epoch Adam steps per epoch.
int EffectiveBatchSize(const DeformerTrainOptions& options, int num_train) {
  const int steps = options.min_batches_per_epoch;
  const int per_epoch = (num_train + steps - 1) / steps;
  return std::max(1, std::min(options.batch_size, std::max(8, per_epoch)));
}

// Early-stopping patience in epochs: options.patience, longer when a small training split's
// epochs have so few Adam steps that `patience` epochs would be fewer than
// min_patience_steps (the validation loss of a few held-out frames has plateaus of that
// length; with 3 steps per epoch, 30 epochs were 90 steps).
int EffectivePatience(const DeformerTrainOptions& options, int num_train, int batch_size) {
  const int steps_per_epoch = std::max(1, (num_train + batch_size - 1) / batch_size);
  const int from_steps = (options.min_patience_steps + steps_per_epoch - 1) / steps_per_epoch;
  return std::max(options.patience, from_steps);
}

// The decoupled weight decay: a fixed part and one inversely proportional to the training
// samples (the loss is a mean over samples, so a Gaussian prior's weight relative to it falls
// as 1 / N; MAP estimation).
double EffectiveWeightDecay(const DeformerTrainOptions& options, int num_train) {
  return options.weight_decay + options.weight_decay_samples / std::max(num_train, 1);
}

// One chunk's buffers for a minibatch gradient.
struct Chunk {
  Matrix<float> x, t;
  MlpLayers<float> grads;
  MlpScratch<float> scratch;
  double loss = 0.0;
};

// The trainer's state across epochs.
class Trainer {
 public:
  Trainer(const DeformerTrainOptions& options, const DeformerNetwork& network,
          const Prepared& train)
      : options_(options),
        train_(train),
        mlp_(ToMlp(network)),
        slope_(network.architecture().negative_slope) {
    row_mask_ = RowMask(network, &masked_vertices_);
    m_.SetZeroLike(mlp_);
    v_.SetZeroLike(mlp_);
    batch_size_ = EffectiveBatchSize(options, static_cast<int>(train.x.cols()));
    const int max_chunks = (batch_size_ + options.chunk_size - 1) / options.chunk_size;
    chunks_.resize(max_chunks);
    for (Chunk& chunk : chunks_) chunk.grads.SetZeroLike(mlp_);
    order_.resize(train.x.cols());
    std::iota(order_.begin(), order_.end(), 0);
    hyper_ = {options.learning_rate, options.beta1, options.beta2, options.epsilon};
  }

  // One pass over the shuffled training split; returns the mean training loss (units^2).
  double Epoch(std::mt19937_64& rng) {
    std::shuffle(order_.begin(), order_.end(), rng);
    const int n = static_cast<int>(order_.size());
    double sum = 0.0;
    for (int start = 0; start < n; start += batch_size_) {
      const int bn = std::min(batch_size_, n - start);
      sum += Step(start, bn) * bn;
    }
    hyper_.learning_rate *= options_.learning_rate_decay;
    return sum / n;
  }

  const MlpLayers<float>& mlp() const { return mlp_; }
  double slope() const { return slope_; }
  const Vector<float>& row_mask() const { return row_mask_; }
  int masked_vertices() const { return masked_vertices_; }

 private:
  // Gradient of minibatch order_[start, start + bn) in fixed chunks, Adam step; returns the
  // minibatch loss.
  double Step(int start, int bn) {
    const int cs = options_.chunk_size;
    const size_t num_chunks = static_cast<size_t>((bn + cs - 1) / cs);
    const float normalizer = static_cast<float>(bn) * static_cast<float>(masked_vertices_);
    ParallelFor(0, num_chunks, [&](size_t c) {
      Chunk& chunk = chunks_[c];
      const int begin = start + static_cast<int>(c) * cs;
      const int nc = std::min(cs, start + bn - begin);
      chunk.x.resize(train_.x.rows(), nc);
      chunk.t.resize(train_.t.rows(), nc);
      for (int k = 0; k < nc; ++k) {
        chunk.x.col(k) = train_.x.col(order_[begin + k]);
        chunk.t.col(k) = train_.t.col(order_[begin + k]);
      }
      for (size_t l = 0; l < chunk.grads.weights.size(); ++l) {
        chunk.grads.weights[l].setZero();
        chunk.grads.biases[l].setZero();
      }
      chunk.loss = deformer_internal::MlpLossAndGradient(mlp_, slope_, chunk.x, chunk.t, row_mask_,
                                                         normalizer, chunk.grads, chunk.scratch);
    });
    // Ordered reduction into chunk 0, then the Adam step per parameter array.
    double loss = chunks_[0].loss;
    for (size_t c = 1; c < num_chunks; ++c) {
      loss += chunks_[c].loss;
      for (size_t l = 0; l < mlp_.weights.size(); ++l) {
        chunks_[0].grads.weights[l] += chunks_[c].grads.weights[l];
        chunks_[0].grads.biases[l] += chunks_[c].grads.biases[l];
      }
    }
    ++step_;
    for (size_t l = 0; l < mlp_.weights.size(); ++l) {
      deformer_internal::AdamStep(hyper_, step_, mlp_.weights[l], chunks_[0].grads.weights[l],
                                  m_.weights[l], v_.weights[l]);
      // Decoupled weight decay (Loshchilov & Hutter 2019, AdamW), weights only.
      if (decay_ > 0.0f) {
        mlp_.weights[l] *= 1.0f - static_cast<float>(hyper_.learning_rate) * decay_;
      }
      deformer_internal::AdamStep(hyper_, step_, mlp_.biases[l], chunks_[0].grads.biases[l],
                                  m_.biases[l], v_.biases[l]);
    }
    return loss;
  }

  const DeformerTrainOptions& options_;
  const Prepared& train_;
  int batch_size_ = 1;
  float decay_ =
      static_cast<float>(EffectiveWeightDecay(options_, static_cast<int>(train_.x.cols())));
  MlpLayers<float> mlp_;
  double slope_;
  Vector<float> row_mask_;
  int masked_vertices_ = 0;
  MlpLayers<float> m_, v_;  // Adam moments
  std::vector<Chunk> chunks_;
  std::vector<int> order_;
  deformer_internal::AdamHyper hyper_;
  long step_ = 0;
};

}  // namespace

void DeformerTrainOptions::Check() const {
  OptionChecker check("DeformerTrainOptions");
  check.InRange("max_epochs", max_epochs, 1, 1000000);
  check.InRange("batch_size", batch_size, 1, 1000000);
  check.InRange("chunk_size", chunk_size, 1, 1000000);
  check.Greater("learning_rate", learning_rate, 0.0);
  check.That("beta1", beta1, beta1 >= 0.0 && beta1 < 1.0, "must be in [0, 1)");
  check.That("beta2", beta2, beta2 >= 0.0 && beta2 < 1.0, "must be in [0, 1)");
  check.Greater("epsilon", epsilon, 0.0);
  check.That("learning_rate_decay", learning_rate_decay,
             learning_rate_decay > 0.0 && learning_rate_decay <= 1.0, "must be in (0, 1]");
  check.InRange("validation_fraction", validation_fraction, 0.0, 0.9);
  check.GreaterEqual("patience", patience, 1);
  check.GreaterEqual("min_patience_steps", min_patience_steps, 0);
  check.InRange("min_improvement", min_improvement, 0.0, 0.5);
  check.InRange("threads", threads, 0, 4096);
  check.GreaterEqual("weight_decay", weight_decay, 0.0);
  check.GreaterEqual("weight_decay_samples", weight_decay_samples, 0.0);
  check.InRange("min_batches_per_epoch", min_batches_per_epoch, 1, 1000000);
}

std::string DeformerTrainSummary::BriefReport() const {
  const double train_mm = train_rms_m.empty() ? 0.0 : 1e3 * train_rms_m[best_epoch];
  return fmt::format(
      "deformer training: {} epochs{}, best epoch {}, train RMS {:.3f} mm, validation RMS "
      "{:.3f} mm ({} train / {} validation samples, {} held-out groups), {:.1f} s",
      epochs_run, stopped_early ? " (stopped early)" : "", best_epoch, train_mm,
      1e3 * best_validation_rms_m, train_samples, validation_samples, validation_groups.size(),
      seconds);
}

nlohmann::json DeformerTrainSummary::ToJson() const {
  return {{"epochs_run", epochs_run},
          {"best_epoch", best_epoch},
          {"train_rms_m", train_rms_m},
          {"validation_rms_m", validation_rms_m},
          {"best_validation_rms_m", best_validation_rms_m},
          {"stopped_early", stopped_early},
          {"seconds", seconds},
          {"train_samples", train_samples},
          {"validation_samples", validation_samples},
          {"validation_groups", validation_groups},
          {"constant_inputs", constant_inputs},
          {"batch_size", batch_size},
          {"patience", patience},
          {"weight_decay", weight_decay}};
}

DeformerTrainSummary TrainDeformer(const DeformerDataset& dataset,
                                   const DeformerTrainOptions& options, DeformerNetwork& network,
                                   ProgressReporter* progress) {
  const auto start_time = std::chrono::steady_clock::now();
  options.Check();
  dataset.Check();
  if (!(dataset.layout == network.layout())) {
    throw InvalidArgument(fmt::format(
        "TrainDeformer: the dataset's layout ({} joints, {} betas, {} vertices) differs from the "
        "network's ({} joints, {} betas, {} vertices)",
        dataset.layout.num_joints, dataset.layout.num_shape, dataset.layout.num_vertices,
        network.layout().num_joints, network.layout().num_shape, network.layout().num_vertices));
  }
  if (dataset.num_samples() == 0) throw InvalidArgument("TrainDeformer: the dataset is empty");
  const Split split = SplitByGroup(dataset, options);
  std::vector<int> zeroed_inputs;
  if (options.normalize_inputs) {
    SetNormalization(dataset, split.train, network);
    zeroed_inputs = ZeroUninformativeInputWeights(dataset, split.train, network);
  }

  DeformerTrainSummary summary;
  summary.train_samples = static_cast<int>(split.train.size());
  summary.validation_samples = static_cast<int>(split.validation.size());
  summary.validation_groups = split.validation_groups;
  summary.constant_inputs = static_cast<int>(zeroed_inputs.size());
  summary.batch_size = EffectiveBatchSize(options, summary.train_samples);
  summary.weight_decay = EffectiveWeightDecay(options, summary.train_samples);
  summary.patience = EffectivePatience(options, summary.train_samples, summary.batch_size);
  const double scale = network.output_scale_m();
  tbb::task_arena arena(options.threads > 0 ? options.threads : NumThreads());
  arena.execute([&] {
    Prepared train = Prepare(dataset, split.train, network);
    const Prepared validation = Prepare(dataset, split.validation, network);
    for (int i : zeroed_inputs) train.x.row(i).setZero();  // no gradient: the weights stay 0
    Trainer trainer(options, network, train);
    MlpLayers<float> best = trainer.mlp();
    double best_criterion = std::numeric_limits<double>::infinity();
    std::mt19937_64 rng(options.seed);
    int since_best = 0;
    for (int epoch = 0; epoch < options.max_epochs; ++epoch) {
      const double train_loss = trainer.Epoch(rng);
      summary.train_rms_m.push_back(scale * std::sqrt(train_loss));
      double criterion = train_loss;
      if (!split.validation.empty()) {
        criterion = EvaluateLoss(trainer.mlp(), trainer.slope(), validation, trainer.row_mask(),
                                 trainer.masked_vertices());
        summary.validation_rms_m.push_back(scale * std::sqrt(criterion));
      }
      ++summary.epochs_run;
      if (!std::isfinite(criterion)) {
        throw NumericalError(
            fmt::format("TrainDeformer: the loss became {} at epoch {}; lower "
                        "learning_rate",
                        criterion, epoch));
      }
      if (criterion < best_criterion * (1.0 - options.min_improvement)) {
        best_criterion = criterion;
        best = trainer.mlp();
        summary.best_epoch = epoch;
        since_best = 0;
      } else {
        ++since_best;
      }
      const std::string status = fmt::format(
          "train {:.3f} mm  validation {:.3f} mm", 1e3 * summary.train_rms_m.back(),
          summary.validation_rms_m.empty() ? 0.0 : 1e3 * summary.validation_rms_m.back());
      FOOTSCAN_LOG_DEBUG("deformer", "epoch {}: {}", epoch, status);
      if (progress != nullptr) {
        progress->SetStatus(status);
        progress->Advance();
      }
      if (since_best >= summary.patience) {
        summary.stopped_early = epoch + 1 < options.max_epochs;
        break;
      }
    }
    FromMlp(best, network);
    summary.best_validation_rms_m = scale * std::sqrt(best_criterion);
  });
  summary.seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start_time).count();
  FOOTSCAN_LOG_INFO("deformer", "{}", summary.BriefReport());
  return summary;
}

double DeformerRms(const DeformerNetwork& network, const DeformerDataset& dataset,
                   const std::vector<int>& columns) {
  dataset.Check();
  if (!(dataset.layout == network.layout())) {
    throw InvalidArgument("DeformerRms: the dataset's layout differs from the network's");
  }
  for (int c : columns) {
    if (c < 0 || c >= dataset.num_samples()) {
      throw InvalidArgument(
          fmt::format("DeformerRms: column {} outside the {} samples", c, dataset.num_samples()));
    }
  }
  std::vector<int> all;
  if (columns.empty()) {
    all.resize(dataset.num_samples());
    std::iota(all.begin(), all.end(), 0);
  }
  const std::vector<int>& used = columns.empty() ? all : columns;
  if (used.empty()) return 0.0;
  const Prepared p = Prepare(dataset, used, network);
  int masked_vertices = 0;
  const Vector<float> row_mask = RowMask(network, &masked_vertices);
  const double loss = EvaluateLoss(ToMlp(network), network.architecture().negative_slope, p,
                                   row_mask, masked_vertices);
  return network.output_scale_m() * std::sqrt(loss);
}

}  // namespace footscan
