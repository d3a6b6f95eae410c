// Training of the deformation network (deformer_network.h) in C++: hand-written backprop per
// layer, mean squared error of the masked offsets in mm^2, Adam (Kingma & Ba 2015, Algorithm 1,
// bias-corrected), shuffled minibatches from a seeded std::mt19937_64, a validation split that
// holds out whole groups (sequences), early stopping with patience and the best weights
// restored. Each minibatch is cut into fixed chunks of columns whose gradients are computed in
// parallel and summed in chunk order, so a run is bit-reproducible for a seed (and independent
// of the thread count). The dataset file format is in docs/deformer-network.md.
//
//   DeformerDataset data = ReadDeformerDataset("train.npz");
//   DeformerNetwork net(data.layout, DeformerArchitecture{}, /*seed=*/1);
//   DeformerTrainSummary summary = TrainDeformer(data, DeformerTrainOptions{}, net);
//   net.Save("deformer.npz");
#pragma once

#include "core/progress.h"
#include "fitting/deformer_network.h"

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include <cstdint>
#include <string>
#include <vector>

namespace footscan {

struct DeformerDataset {
  DeformerLayout layout;
  Eigen::MatrixXf inputs;   // input_size x N (DeformerNetwork::PackInput columns)
  Eigen::MatrixXf targets;  // output_size x N: rest-pose offsets, metres
  std::vector<int> groups;  // N: a sequence id per sample (the held-out split is by group)
  std::vector<std::string> group_names;  // one per distinct group id (e.g. "subject-3/rocking")

  int num_samples() const { return static_cast<int>(inputs.cols()); }
  // InvalidArgument naming the inconsistency (sizes, group ids outside group_names, NaN).
  void Check() const;
};

// .npz, atomic (docs/deformer-network.md).
void WriteDeformerDataset(const std::string& path, const DeformerDataset& dataset);
// ParseError naming the file, the key and the expectation.
DeformerDataset ReadDeformerDataset(const std::string& path);

struct DeformerTrainOptions {
  int max_epochs = 300;              // passes over the training split, >= 1
  int batch_size = 64;               // samples per minibatch (Adam step), >= 1
  int chunk_size = 32;               // columns per parallel gradient chunk, >= 1
  double learning_rate = 1e-3;       // Adam step size alpha, > 0
  double beta1 = 0.9;                // Adam first-moment decay, in [0, 1)
  double beta2 = 0.999;              // Adam second-moment decay, in [0, 1)
  double epsilon = 1e-8;             // Adam denominator guard, > 0
  double learning_rate_decay = 1.0;  // alpha multiplied by this after every epoch, in (0, 1]
  double validation_fraction = 0.2;  // share of samples held out (whole groups, or the last
                                     // frames of a single group), in [0, 0.9]
  bool allow_no_validation = false;  // true: validation_fraction = 0 is accepted (no held-out
                                     // samples, the training loss decides); else an error
  double weight_decay = 0.0;         // decoupled weight decay (AdamW) on the weights, not the
                                     // biases: w -= alpha * decay * w per step, with decay =
                                     // weight_decay + weight_decay_samples / (training samples)
  double weight_decay_samples = 230.0;  // the decay's part that falls with the data set's size
                                        // (a Gaussian prior against a mean loss): 10 for the
                                        // demo's 23 samples, 0.2 for 1,200; >= 0
  int min_batches_per_epoch = 4;     // the minibatch shrinks (down to 8 samples) so that an
                                     // epoch of a small training split has this many steps, >= 1
  int patience = 30;                 // epochs without a better validation loss before stopping
  int min_patience_steps = 300;      // the patience is at least this many Adam steps (epochs of
                                     // a small training split are a few steps), >= 0
  double min_improvement = 1e-4;     // relative decrease of the validation loss that counts
  bool normalize_inputs = true;      // set the network's input normalisation from the data
  uint64_t seed = 1;                 // shuffling and validation split
  int threads = 0;                   // worker threads for the chunks (0 = NumThreads())
  void Check() const;
};

struct DeformerTrainSummary {
  int epochs_run = 0;
  int best_epoch = -1;                   // 0-based epoch whose weights were kept
  std::vector<double> train_rms_m;       // per epoch, RMS of the masked offset error, metres
  std::vector<double> validation_rms_m;  // per epoch (empty without a validation split)
  double best_validation_rms_m = 0.0;    // at best_epoch (train RMS without validation)
  bool stopped_early = false;
  double seconds = 0.0;
  int train_samples = 0;
  int validation_samples = 0;
  std::vector<std::string> validation_groups;  // names of the held-out groups
  int constant_inputs = 0;  // inputs constant or nearly so over the training split (spread
                            // below a quarter of the normalisation floor): first-layer weights 0
  int batch_size = 0;       // the minibatch size used (options.batch_size or smaller)
  int patience = 0;         // the early-stopping patience used (epochs; >= options.patience)
  double weight_decay = 0;  // the decay used (weight_decay + weight_decay_samples / samples)

  std::string BriefReport() const;
  nlohmann::json ToJson() const;
};

// Trains `network` in place (its layout must equal the dataset's); seeded and reproducible for
// a given thread count; reports epochs and losses through `progress` (may be null; its total
// should be options.max_epochs).
// Refuses (InvalidArgument naming the dataset's groups and the counts) to train without
// held-out samples unless options.allow_no_validation: a network that only follows its
// training loss memorises a small set. With one group, the last validation_fraction of its
// samples (a contiguous block of frames, dataset order) is held out. Inputs are normalised by
// their training mean and standard deviation, floored (pose 0.05, betas 1: they are
// unit-variance over the population, contact 0.2). The first-layer weights of inputs that are
// constant, or spread less than a quarter of their floor, over the training split (the betas of
// a single subject, whose per-session estimates differ by a few hundredths; a contact label
// never set) are zeroed and stay 0: they cannot be learnt from the data and would only carry
// the initialisation's noise into predictions for other inputs.
DeformerTrainSummary TrainDeformer(const DeformerDataset& dataset,
                                   const DeformerTrainOptions& options, DeformerNetwork& network,
                                   ProgressReporter* progress = nullptr);

// Root mean square of the masked offset error of `network` on the given samples (all when
// `columns` is empty), metres. For evaluation and tests.
double DeformerRms(const DeformerNetwork& network, const DeformerDataset& dataset,
                   const std::vector<int>& columns = {});

}  // namespace footscan
