#include "fitting/deformer_training.h"

#include "core/error.h"
#include "fitting/deformer_internal.h"
#include "fitting/deformer_synthetic.h"
#include "fitting/npz.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <functional>
#include <numeric>

namespace footscan {
namespace {

// A small layout keeps every training run well under a second.
DeformerLayout SmallLayout() { return DeformerLayout{3, 2, 40}; }
DeformerArchitecture SmallArchitecture() {
  return DeformerArchitecture{{64, 32}, 16, {32, 64}, 0.1};
}

DeformerDataset SmallDataset(double noise_m = 0.0, int num_groups = 8) {
  SyntheticDeformerOptions options;
  options.layout = SmallLayout();
  options.num_groups = num_groups;
  options.samples_per_group = 480 / num_groups;
  options.noise_m = noise_m;
  return MakeSyntheticDeformerDataset(options);
}

DeformerTrainOptions FastOptions() {
  DeformerTrainOptions options;
  options.max_epochs = 120;
  options.batch_size = 32;
  options.chunk_size = 8;
  options.learning_rate = 3e-3;
  options.validation_fraction = 0.25;
  options.patience = 20;
  options.threads = 2;
  return options;
}

// RMS vertex offset of the targets (the error of predicting no deformation), metres.
double TargetRms(const DeformerDataset& data, const std::vector<int>& columns) {
  double sum = 0.0;
  for (int c : columns) sum += data.targets.col(c).cast<double>().squaredNorm();
  return std::sqrt(sum / (columns.size() * data.layout.num_vertices));
}

std::vector<int> ColumnsOfGroups(const DeformerDataset& data, const std::vector<std::string>& names,
                                 bool inside) {
  std::vector<int> columns;
  for (int i = 0; i < data.num_samples(); ++i) {
    const bool held =
        std::find(names.begin(), names.end(), data.group_names[data.groups[i]]) != names.end();
    if (held == inside) columns.push_back(i);
  }
  return columns;
}

bool SameWeights(const DeformerNetwork& a, const DeformerNetwork& b) {
  for (size_t l = 0; l < a.layers().size(); ++l) {
    if (a.layers()[l].weight != b.layers()[l].weight || a.layers()[l].bias != b.layers()[l].bias) {
      return false;
    }
  }
  return a.input_shift() == b.input_shift() && a.input_scale() == b.input_scale();
}

TEST(DeformerTraining, LearnsTheSyntheticDeformationOnHeldOutSequences) {
  const DeformerDataset data = SmallDataset(0.0, 16);
  DeformerNetwork net(data.layout, SmallArchitecture(), 1);
  ProgressReporter progress("train", 120, ProgressReporter::Mode::kNever);
  const DeformerTrainSummary summary = TrainDeformer(data, FastOptions(), net, &progress);
  ASSERT_EQ(summary.validation_groups.size(), 4u);  // 4 of 16 equal groups = 25 %
  const std::vector<int> held = ColumnsOfGroups(data, summary.validation_groups, true);
  EXPECT_EQ(summary.validation_samples, 120);
  EXPECT_EQ(summary.train_samples, 360);
  EXPECT_EQ(static_cast<int>(held.size()), summary.validation_samples);
  EXPECT_EQ(progress.done(), static_cast<size_t>(summary.epochs_run));
  EXPECT_EQ(summary.validation_rms_m.size(), static_cast<size_t>(summary.epochs_run));
  // The restored weights are those of the best epoch.
  const double validation_rms = DeformerRms(net, data, held);
  EXPECT_NEAR(validation_rms, summary.best_validation_rms_m, 1e-3 * validation_rms);
  EXPECT_NEAR(summary.validation_rms_m[summary.best_epoch], summary.best_validation_rms_m, 1e-12);
  const double baseline = TargetRms(data, held);
  EXPECT_GT(baseline, 1.5e-3);  // about 2 mm of deformation to learn
  // Measured: 0.17 mm validation RMS on the 4 unseen sequences (8 % of the baseline), 0.13 mm
  // on the training ones; the held-out error is mostly the betas of unseen subjects (only 12
  // beta pairs to learn their effect from).
  EXPECT_LT(validation_rms, 0.25e-3);
  EXPECT_LT(summary.train_rms_m[summary.best_epoch], 0.2e-3);
  const nlohmann::json json = summary.ToJson();
  EXPECT_EQ(json["epochs_run"], summary.epochs_run);
  EXPECT_EQ(json["validation_groups"].size(), 4u);
}

TEST(DeformerTraining, BitReproducibleForASeedAndIndependentOfThreads) {
  const DeformerDataset data = SmallDataset();
  DeformerTrainOptions options = FastOptions();
  options.max_epochs = 8;
  DeformerNetwork a(data.layout, SmallArchitecture(), 3), b(data.layout, SmallArchitecture(), 3);
  DeformerNetwork c(data.layout, SmallArchitecture(), 3), d(data.layout, SmallArchitecture(), 3);
  const DeformerTrainSummary sa = TrainDeformer(data, options, a);
  const DeformerTrainSummary sb = TrainDeformer(data, options, b);
  options.threads = 1;
  const DeformerTrainSummary sc = TrainDeformer(data, options, c);
  EXPECT_TRUE(SameWeights(a, b));
  EXPECT_EQ(sa.train_rms_m, sb.train_rms_m);
  EXPECT_EQ(sa.validation_rms_m, sb.validation_rms_m);
  EXPECT_TRUE(SameWeights(a, c));  // fixed chunks, ordered reduction
  EXPECT_EQ(sa.validation_rms_m, sc.validation_rms_m);
  options.seed = 4;
  TrainDeformer(data, options, d);
  EXPECT_FALSE(SameWeights(a, d));
}

TEST(DeformerTraining, StopsEarlyOnNoiseAndRestoresTheBestEpoch) {
  // Targets that are pure noise: the validation loss cannot improve for long.
  SyntheticDeformerOptions synthetic;
  synthetic.layout = SmallLayout();
  synthetic.max_offset_m = 1e-9;
  synthetic.noise_m = 2e-3;
  const DeformerDataset data = MakeSyntheticDeformerDataset(synthetic);
  DeformerTrainOptions options = FastOptions();
  options.patience = 4;
  options.min_patience_steps = 0;
  DeformerNetwork net(data.layout, SmallArchitecture(), 2);
  const DeformerTrainSummary summary = TrainDeformer(data, options, net);
  EXPECT_EQ(summary.patience, 4);
  EXPECT_TRUE(summary.stopped_early);
  EXPECT_LT(summary.epochs_run, options.max_epochs);
  EXPECT_EQ(summary.best_epoch, summary.epochs_run - 1 - options.patience);
  const std::vector<int> held = ColumnsOfGroups(data, summary.validation_groups, true);
  EXPECT_NEAR(DeformerRms(net, data, held), summary.best_validation_rms_m,
              1e-3 * summary.best_validation_rms_m);
  // Noise of 2 mm per coordinate: no network does much better than sqrt(3) x 2 mm per vertex.
  EXPECT_GT(summary.best_validation_rms_m, 3.0e-3);

  // A small training split has few Adam steps per epoch: one group of 60 frames, its last 15
  // held out, 45 trained in minibatches of 12 = 4 steps per epoch, so min_patience_steps = 40
  // makes the patience 10 epochs instead of 4.
  DeformerDataset small = data;
  small.inputs.conservativeResize(Eigen::NoChange, 60);
  small.targets.conservativeResize(Eigen::NoChange, 60);
  small.groups.resize(60);
  small.group_names.resize(1);
  options.min_patience_steps = 40;
  DeformerNetwork small_net(small.layout, SmallArchitecture(), 2);
  const DeformerTrainSummary small_summary = TrainDeformer(small, options, small_net);
  EXPECT_EQ(small_summary.train_samples, 45);
  EXPECT_EQ(small_summary.batch_size, 12);
  EXPECT_EQ(small_summary.patience, 10);
  EXPECT_EQ(small_summary.ToJson()["patience"], 10);
  EXPECT_TRUE(small_summary.stopped_early);
  EXPECT_EQ(small_summary.best_epoch, small_summary.epochs_run - 1 - 10);
}

TEST(DeformerTraining, MaskedOutVerticesAreIgnoredAndNeverMoved) {
  DeformerDataset data = SmallDataset(0.0, 16);
  data.targets.bottomRows(30).setConstant(0.5f);  // garbage on the last 10 (stub) vertices
  DeformerNetwork net(data.layout, SmallArchitecture(), 5);
  Eigen::VectorXf mask = Eigen::VectorXf::Ones(40);
  mask.tail(10).setZero();
  net.set_mask(mask);
  DeformerTrainOptions options = FastOptions();
  options.max_epochs = 60;
  const DeformerTrainSummary summary = TrainDeformer(data, options, net);
  // Measured 0.2 mm: the 0.5 m garbage on the stub did not count.
  EXPECT_LT(summary.best_validation_rms_m, 0.3e-3);
  Eigen::MatrixXf offsets(120, data.num_samples());
  DeformerWorkspace workspace;
  net.Predict(data.inputs, offsets, workspace);
  EXPECT_EQ(offsets.bottomRows(30).cwiseAbs().maxCoeff(), 0.0f);
  EXPECT_GT(offsets.topRows(90).cwiseAbs().maxCoeff(), 1e-3f);
}

TEST(DeformerTraining, RefusesBadOptionsAndMismatchedInput) {
  const DeformerDataset data = SmallDataset();
  DeformerTrainOptions options = FastOptions();
  options.batch_size = 0;
  DeformerNetwork net(data.layout, SmallArchitecture(), 1);
  try {
    TrainDeformer(data, options, net);
    FAIL();
  } catch (const InvalidArgument& e) {
    EXPECT_STREQ(e.what(), "DeformerTrainOptions::batch_size = 0: must be in [1, 1000000]");
  }
  DeformerNetwork other(DeformerLayout{}, SmallArchitecture(), 1);
  EXPECT_THROW(TrainDeformer(data, FastOptions(), other), InvalidArgument);
  DeformerDataset broken = data;
  broken.groups[3] = 8;
  EXPECT_THROW(TrainDeformer(broken, FastOptions(), net), InvalidArgument);
}

// Without held-out samples the training loss alone decides and a small set is memorised: that
// is refused, naming the dataset's groups and counts, unless asked for explicitly.
TEST(DeformerTraining, RefusesToTrainWithoutValidationUnlessAllowed) {
  const DeformerDataset data = SmallDataset();
  DeformerTrainOptions options = FastOptions();
  options.validation_fraction = 0.0;
  options.max_epochs = 3;
  DeformerNetwork net(data.layout, SmallArchitecture(), 1);
  try {
    TrainDeformer(data, options, net);
    FAIL() << "trained without held-out samples";
  } catch (const InvalidArgument& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("480 samples in 8 group(s) ('synthetic-0/rocking'"), std::string::npos)
        << what;
    EXPECT_NE(what.find("allow_no_validation"), std::string::npos) << what;
  }
  options.allow_no_validation = true;
  const DeformerTrainSummary summary = TrainDeformer(data, options, net);
  EXPECT_EQ(summary.train_samples, 480);
  EXPECT_EQ(summary.validation_samples, 0);
  EXPECT_TRUE(summary.validation_rms_m.empty());
}

// One sequence: its last frames (a contiguous block) are held out, and the reported validation
// RMS is the network's on exactly those samples. One sample cannot be split.
TEST(DeformerTraining, OneGroupHoldsOutItsLastFrames) {
  DeformerDataset data = SmallDataset();
  std::fill(data.groups.begin(), data.groups.end(), 0);
  DeformerTrainOptions options = FastOptions();
  options.max_epochs = 20;
  DeformerNetwork net(data.layout, SmallArchitecture(), 1);
  const DeformerTrainSummary summary = TrainDeformer(data, options, net);
  EXPECT_EQ(summary.train_samples, 360);
  EXPECT_EQ(summary.validation_samples, 120);
  ASSERT_EQ(summary.validation_groups.size(), 1u);
  EXPECT_EQ(summary.validation_groups[0], "synthetic-0/rocking (last 120 of 480 samples)");
  std::vector<int> last(120);
  std::iota(last.begin(), last.end(), 360);
  EXPECT_NEAR(DeformerRms(net, data, last), summary.best_validation_rms_m,
              1e-3 * summary.best_validation_rms_m);

  DeformerDataset single = data;
  single.inputs.conservativeResize(Eigen::NoChange, 1);
  single.targets.conservativeResize(Eigen::NoChange, 1);
  single.groups.resize(1);
  try {
    TrainDeformer(single, options, net);
    FAIL() << "a single sample was split";
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("1 samples in 1 group(s)"), std::string::npos)
        << e.what();
  }
}

// Inputs constant over the training split (one subject's betas) get zero first-layer weights:
// another value of them changes no prediction, where the random initial weights would.
TEST(DeformerTraining, InputsConstantInTrainingDoNotChangePredictions) {
  DeformerDataset data = SmallDataset();
  const int beta_row = 4 * data.layout.num_joints;  // the first beta
  data.inputs.row(beta_row).setConstant(0.3f);
  data.inputs.row(beta_row + 1).setConstant(-0.2f);
  DeformerTrainOptions options = FastOptions();
  options.max_epochs = 10;
  DeformerNetwork net(data.layout, SmallArchitecture(), 3);
  const DeformerTrainSummary summary = TrainDeformer(data, options, net);
  EXPECT_GE(summary.constant_inputs, 2);
  EXPECT_EQ(net.layers()[0].weight.col(beta_row).cwiseAbs().maxCoeff(), 0.0f);
  Eigen::MatrixXf inputs = data.inputs.leftCols(8);
  Eigen::MatrixXf offsets(data.layout.output_size(), 8), other(data.layout.output_size(), 8);
  DeformerWorkspace workspace;
  net.Predict(inputs, offsets, workspace);
  inputs.row(beta_row).setConstant(2.5f);  // a subject 2.5 standard deviations away
  inputs.row(beta_row + 1).setConstant(-1.5f);
  net.Predict(inputs, other, workspace);
  EXPECT_EQ((offsets - other).cwiseAbs().maxCoeff(), 0.0f);
  EXPECT_GT(offsets.cwiseAbs().maxCoeff(), 1e-4f);
}

// One subject's betas are not exactly constant over its sessions (each session estimates the
// shape anew: a few hundredths apart). They are normalised with the population's standard
// deviation (1) instead of their own, and, spread less than a quarter of it, get zero weights
// that stay 0 through training: another subject 2 away changes no prediction. (Session 4's
// demo normalised them by 0.05: the other subject entered at 40 and got 2.5x offsets.)
TEST(DeformerTraining, NearlyConstantBetasDoNotChangePredictions) {
  DeformerDataset data = SmallDataset();
  const int beta_row = 4 * data.layout.num_joints;
  for (int c = 0; c < data.num_samples(); ++c) {
    data.inputs(beta_row, c) = 0.3f + 0.03f * static_cast<float>(data.groups[c] % 3);
    data.inputs(beta_row + 1, c) = -0.2f - 0.02f * static_cast<float>(data.groups[c] % 2);
  }
  DeformerTrainOptions options = FastOptions();
  options.max_epochs = 20;
  DeformerNetwork net(data.layout, SmallArchitecture(), 3);
  const DeformerTrainSummary summary = TrainDeformer(data, options, net);
  EXPECT_GE(summary.constant_inputs, 2);
  EXPECT_EQ(net.input_scale()[beta_row], 1.0f);  // floored at the population's 1
  EXPECT_EQ(net.layers()[0].weight.col(beta_row).cwiseAbs().maxCoeff(), 0.0f);
  EXPECT_EQ(net.layers()[0].weight.col(beta_row + 1).cwiseAbs().maxCoeff(), 0.0f);
  Eigen::MatrixXf inputs = data.inputs.leftCols(8);
  Eigen::MatrixXf offsets(data.layout.output_size(), 8), other(data.layout.output_size(), 8);
  DeformerWorkspace workspace;
  net.Predict(inputs, offsets, workspace);
  inputs.row(beta_row).setConstant(2.3f);
  inputs.row(beta_row + 1).setConstant(-1.5f);
  net.Predict(inputs, other, workspace);
  EXPECT_EQ((offsets - other).cwiseAbs().maxCoeff(), 0.0f);
  EXPECT_GT(offsets.cwiseAbs().maxCoeff(), 1e-4f);
}

// Decoupled weight decay shrinks the weights against the same run without it; a small training
// split gets smaller minibatches (at least min_batches_per_epoch Adam steps per epoch, >= 8).
TEST(DeformerTraining, WeightDecayShrinksWeightsAndSmallSetsGetSmallBatches) {
  const DeformerDataset data = SmallDataset();
  DeformerTrainOptions options = FastOptions();
  options.max_epochs = 15;
  options.patience = 100;
  options.weight_decay_samples = 0.0;
  auto weight_norm = [&](double decay) {
    options.weight_decay = decay;
    DeformerNetwork net(data.layout, SmallArchitecture(), 4);
    TrainDeformer(data, options, net);
    double sum = 0.0;
    for (const DeformerLayer& layer : net.layers()) sum += layer.weight.squaredNorm();
    return std::sqrt(sum);
  };
  const double plain = weight_norm(0.0);
  const double decayed = weight_norm(50.0);  // alpha 3e-3 x 50: 15 % per step
  EXPECT_LT(decayed, 0.5 * plain) << plain << " " << decayed;

  DeformerDataset small = SmallDataset(0.0, 16);  // 30 samples per group
  small.inputs.conservativeResize(Eigen::NoChange, 60);
  small.targets.conservativeResize(Eigen::NoChange, 60);
  small.groups.resize(60);
  small.group_names.resize(2);
  options = FastOptions();
  options.max_epochs = 2;
  DeformerNetwork net(small.layout, SmallArchitecture(), 1);
  const DeformerTrainSummary summary = TrainDeformer(small, options, net);
  EXPECT_EQ(summary.train_samples, 30);
  EXPECT_EQ(summary.batch_size, 8);  // ceil(30 / 4) = 8 < batch_size 32
  // The default decay falls with the training set: 230 / 30 samples.
  EXPECT_NEAR(summary.weight_decay, 230.0 / 30.0, 1e-12);
  EXPECT_EQ(summary.ToJson()["weight_decay"], summary.weight_decay);
}

class DeformerDatasetFileTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::path(FOOTSCAN_BINARY_DIR) / "test_tmp" / "deformer_training_test";
    std::filesystem::create_directories(dir_);
  }
  std::string Path(const std::string& name) const { return (dir_ / name).string(); }

  void Rewrite(const std::string& from, const std::string& to, const std::string& key,
               const std::function<void(NpyArray&)>& edit) {
    const NpzReader reader(from);
    NpzWriter writer;
    for (const std::string& k : reader.keys()) {
      NpyArray array = reader.Read(k);
      if (k == key) edit(array);
      if (!array.shape.empty() || k != key) writer.Add(k, array);
    }
    writer.Write(to);
  }

  void ExpectParseError(const std::string& path, const std::string& key,
                        const std::string& expectation) {
    try {
      ReadDeformerDataset(path);
      ADD_FAILURE() << "no error for " << key;
    } catch (const ParseError& e) {
      EXPECT_EQ(e.file(), path);
      EXPECT_EQ(e.field(), key) << e.what();
      EXPECT_NE(std::string(e.what()).find(expectation), std::string::npos) << e.what();
    }
  }

  std::filesystem::path dir_;
};

TEST_F(DeformerDatasetFileTest, RoundTripIsExact) {
  const DeformerDataset data = SmallDataset(1e-4);
  WriteDeformerDataset(Path("data.npz"), data);
  const DeformerDataset read = ReadDeformerDataset(Path("data.npz"));
  EXPECT_EQ(read.layout, data.layout);
  EXPECT_EQ(read.inputs, data.inputs);
  EXPECT_EQ(read.targets, data.targets);
  EXPECT_EQ(read.groups, data.groups);
  EXPECT_EQ(read.group_names, data.group_names);
  EXPECT_EQ(read.group_names[3], "synthetic-3/rocking");
}

TEST_F(DeformerDatasetFileTest, CorruptFilesGiveParseErrorsNamingTheKey) {
  const DeformerDataset data = SmallDataset();
  const std::string good = Path("good.npz"), bad = Path("bad.npz");
  WriteDeformerDataset(good, data);
  Rewrite(good, bad, "targets", [](NpyArray& a) { a.shape.clear(); });  // drops the key
  ExpectParseError(bad, "targets", "missing key");
  Rewrite(good, bad, "inputs", [](NpyArray& a) { a.shape = {a.shape[1], a.shape[0]}; });
  ExpectParseError(bad, "inputs", "shape (54, 480), expected (480, 54)");
  Rewrite(good, bad, "groups", [](NpyArray& a) {
    const int32_t nine = 9;
    std::memcpy(a.data.data() + 4 * 17, &nine, 4);
  });
  ExpectParseError(bad, "groups", "element 17 is 9, expected a group id in [0, 8)");
  Rewrite(good, bad, "num_groups", [](NpyArray& a) {
    const int32_t seven = 7;
    std::memcpy(a.data.data(), &seven, 4);
  });
  ExpectParseError(bad, "group_names", "8 newline-separated names, expected num_groups = 7");
  Rewrite(good, bad, "layout", [](NpyArray& a) {
    const int32_t fifty = 50;
    std::memcpy(a.data.data() + 8, &fifty, 4);
  });
  ExpectParseError(bad, "inputs", "expected (480, 64)");
  Rewrite(good, bad, "targets", [](NpyArray& a) {
    const float nan = std::nanf("");
    std::memcpy(a.data.data() + 40, &nan, 4);
  });
  ExpectParseError(bad, "targets", "element 10 is nan");
  Rewrite(good, bad, "format", [](NpyArray& a) { a = deformer_internal::StringArray("x"); });
  ExpectParseError(bad, "format", "expected \"footscan-deformer-dataset\"");
}

}  // namespace
}  // namespace footscan
