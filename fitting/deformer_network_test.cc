#include "fitting/deformer_network.h"

#include "core/error.h"
#include "fitting/deformer_internal.h"
#include "fitting/npz.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <numbers>
#include <random>

// Counts heap allocations (malloc is what Eigen and operator new both end in) while enabled:
// the zero-allocation claim of Predict is checked against it.
extern "C" void* __libc_malloc(size_t size) noexcept;
namespace {
long g_malloc_count = 0;
bool g_count_mallocs = false;
}  // namespace
extern "C" void* malloc(size_t size) noexcept {
  if (g_count_mallocs) ++g_malloc_count;
  return __libc_malloc(size);
}

namespace footscan {
namespace {

using deformer_internal::Matrix;
using deformer_internal::MlpLayers;
using deformer_internal::MlpScratch;
using deformer_internal::Vector;

Matrix<double> RandomMatrix(int rows, int cols, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> uniform(-1.0, 1.0);
  Matrix<double> m(rows, cols);
  for (Eigen::Index i = 0; i < m.size(); ++i) m.data()[i] = uniform(rng);
  return m;
}

// Central difference of f at every coefficient of `x` (perturbed in place), step h.
Matrix<double> NumericGradient(const std::function<double()>& f, Matrix<double>& x, double h) {
  Matrix<double> grad(x.rows(), x.cols());
  for (Eigen::Index i = 0; i < x.size(); ++i) {
    const double saved = x.data()[i];
    x.data()[i] = saved + h;
    const double plus = f();
    x.data()[i] = saved - h;
    const double minus = f();
    x.data()[i] = saved;
    grad.data()[i] = (plus - minus) / (2.0 * h);
  }
  return grad;
}

// Linear layer: L = sum(G .* (W X + b)) has dL/dW = G X^T, dL/db = G 1, dL/dX = W^T G.
TEST(DeformerLayers, LinearGradientsMatchCentralDifferences) {
  std::mt19937_64 rng(3);
  Matrix<double> w = RandomMatrix(150, 7, rng), x = RandomMatrix(7, 5, rng);
  Matrix<double> b = RandomMatrix(150, 1, rng);
  const Matrix<double> g = RandomMatrix(150, 5, rng);
  auto loss = [&] {
    Matrix<double> y(150, 5);
    const Vector<double> bias = b.col(0);
    deformer_internal::LinearForward(w, bias, x, y);
    return (g.array() * y.array()).sum();
  };
  Matrix<double> dw = Matrix<double>::Zero(150, 7), dx(7, 5);
  Vector<double> db = Vector<double>::Zero(150);
  deformer_internal::LinearBackwardParams(x, g, dw, db);
  deformer_internal::LinearBackwardInput(w, g, dx);
  // A linear function: central differences are exact up to rounding (1e-9 of values ~ 5).
  EXPECT_LT((NumericGradient(loss, w, 1e-4) - dw).cwiseAbs().maxCoeff(), 1e-8);
  EXPECT_LT((NumericGradient(loss, x, 1e-4) - dx).cwiseAbs().maxCoeff(), 1e-8);
  EXPECT_LT((NumericGradient(loss, b, 1e-4) - db).cwiseAbs().maxCoeff(), 1e-8);
}

TEST(DeformerLayers, LeakyReluGradientMatchesCentralDifferences) {
  std::mt19937_64 rng(4);
  Matrix<double> x = RandomMatrix(20, 6, rng);
  // Keep inputs away from the kink at 0 so that the step 1e-5 never crosses it.
  for (Eigen::Index i = 0; i < x.size(); ++i) {
    if (std::abs(x.data()[i]) < 1e-2) x.data()[i] = 0.5;
  }
  const Matrix<double> g = RandomMatrix(20, 6, rng);
  auto loss = [&] {
    Matrix<double> y = x;
    deformer_internal::LeakyReluForward(y, 0.1);
    return (g.array() * y.array()).sum();
  };
  Matrix<double> y = x;
  deformer_internal::LeakyReluForward(y, 0.1);
  EXPECT_DOUBLE_EQ(y(0, 0), x(0, 0) > 0 ? x(0, 0) : 0.1 * x(0, 0));
  Matrix<double> dx = g;
  deformer_internal::LeakyReluBackward(y, dx, 0.1);
  EXPECT_LT((NumericGradient(loss, x, 1e-5) - dx).cwiseAbs().maxCoeff(), 1e-9);
}

TEST(DeformerLayers, MaskedLossGradientMatchesCentralDifferences) {
  std::mt19937_64 rng(5);
  Matrix<double> o = RandomMatrix(9, 4, rng);
  const Matrix<double> t = RandomMatrix(9, 4, rng);
  Vector<double> mask(9);
  mask << 1, 1, 1, 0, 0, 0, 0.5, 0.5, 0.5;  // vertex 1 masked out, vertex 2 half
  const double normalizer = 4 * 2;          // samples x deformable vertices
  auto loss = [&] {
    return deformer_internal::MaskedSquaredError<double>(o, t, mask, normalizer, nullptr);
  };
  Matrix<double> grad;
  const double value = deformer_internal::MaskedSquaredError<double>(o, t, mask, normalizer, &grad);
  double expected = 0.0;
  for (int n = 0; n < 4; ++n) {
    for (int r = 0; r < 9; ++r) {
      if (mask[r] > 0) expected += std::pow(mask[r] * o(r, n) - t(r, n), 2);
    }
  }
  EXPECT_NEAR(value, expected / normalizer, 1e-14);
  EXPECT_EQ(grad.middleRows(3, 3).cwiseAbs().maxCoeff(), 0.0);
  // Quadratic: central differences exact up to rounding.
  EXPECT_LT((NumericGradient(loss, o, 1e-4) - grad).cwiseAbs().maxCoeff(), 1e-9);
}

MlpLayers<double> RandomMlp(const std::vector<int>& sizes, std::mt19937_64& rng) {
  MlpLayers<double> mlp;
  for (size_t l = 0; l + 1 < sizes.size(); ++l) {
    mlp.weights.push_back(RandomMatrix(sizes[l + 1], sizes[l], rng) / std::sqrt(sizes[l]));
    mlp.biases.push_back(RandomMatrix(sizes[l + 1], 1, rng).col(0) * 0.1);
  }
  return mlp;
}

// The whole perceptron (linear + LeakyReLU stack + masked loss) in double.
TEST(DeformerLayers, NetworkGradientMatchesCentralDifferences) {
  std::mt19937_64 rng(6);
  MlpLayers<double> mlp = RandomMlp({11, 9, 4, 7, 12}, rng);
  const Matrix<double> x = RandomMatrix(11, 6, rng), t = RandomMatrix(12, 6, rng);
  Vector<double> mask = Vector<double>::Ones(12);
  mask.segment<3>(3).setZero();
  MlpLayers<double> grads;
  grads.SetZeroLike(mlp);
  MlpScratch<double> scratch;
  deformer_internal::MlpLossAndGradient(mlp, 0.1, x, t, mask, 18.0, grads, scratch);
  auto loss = [&] {
    MlpLayers<double> unused;
    unused.SetZeroLike(mlp);
    MlpScratch<double> s;
    return deformer_internal::MlpLossAndGradient(mlp, 0.1, x, t, mask, 18.0, unused, s);
  };
  for (size_t l = 0; l < mlp.weights.size(); ++l) {
    // Piecewise quadratic; a step of 1e-6 crosses a LeakyReLU kink with negligible odds.
    EXPECT_LT(
        (NumericGradient(loss, mlp.weights[l], 1e-6) - grads.weights[l]).cwiseAbs().maxCoeff(),
        1e-7)
        << "layer " << l;
    Matrix<double> bias = mlp.biases[l];
    auto bias_loss = [&] {
      mlp.biases[l] = bias.col(0);
      return loss();
    };
    const Matrix<double> numeric = NumericGradient(bias_loss, bias, 1e-6);
    mlp.biases[l] = bias.col(0);
    EXPECT_LT((numeric - grads.biases[l]).cwiseAbs().maxCoeff(), 1e-7) << "layer " << l;
  }
}

// The float path used in training agrees with the double one on the default architecture.
TEST(DeformerLayers, FloatGradientAgreesWithDouble) {
  const DeformerNetwork net(DeformerLayout{}, DeformerArchitecture{}, 11);
  MlpLayers<float> mlp_f;
  MlpLayers<double> mlp_d;
  for (const DeformerLayer& layer : net.layers()) {
    mlp_f.weights.push_back(layer.weight);
    mlp_f.biases.push_back(layer.bias);
    mlp_d.weights.push_back(layer.weight.cast<double>());
    mlp_d.biases.push_back(layer.bias.cast<double>());
  }
  std::mt19937_64 rng(12);
  const Matrix<double> x = RandomMatrix(320, 8, rng), t = 3.0 * RandomMatrix(798, 8, rng);
  const Vector<double> mask = Vector<double>::Ones(798);
  MlpLayers<float> grads_f;
  MlpLayers<double> grads_d;
  grads_f.SetZeroLike(mlp_f);
  grads_d.SetZeroLike(mlp_d);
  MlpScratch<float> sf;
  MlpScratch<double> sd;
  const float lf = deformer_internal::MlpLossAndGradient<float>(
      mlp_f, 0.1, x.cast<float>(), t.cast<float>(), mask.cast<float>(), 8.0f * 266, grads_f, sf);
  const double ld =
      deformer_internal::MlpLossAndGradient(mlp_d, 0.1, x, t, mask, 8.0 * 266, grads_d, sd);
  EXPECT_NEAR(lf, ld, 1e-5 * ld);
  for (size_t l = 0; l < mlp_d.weights.size(); ++l) {
    const double scale = grads_d.weights[l].cwiseAbs().maxCoeff();
    EXPECT_LT((grads_f.weights[l].cast<double>() - grads_d.weights[l]).cwiseAbs().maxCoeff(),
              1e-4 * scale)
        << "layer " << l;
  }
}

// Two Adam steps on three parameters, against Kingma & Ba's Algorithm 1 by hand.
TEST(DeformerLayers, AdamStepMatchesHandComputation) {
  deformer_internal::AdamHyper hyper{0.01, 0.9, 0.999, 1e-8};
  Vector<double> p(3), m = Vector<double>::Zero(3), v = Vector<double>::Zero(3), g(3);
  p << 1.0, -2.0, 0.5;
  g << 0.5, -1.0, 0.0;
  deformer_internal::AdamStep(hyper, 1, p, g, m, v);
  // t = 1: m = 0.1 g, v = 0.001 g^2, m_hat = g, v_hat = g^2: p -= 0.01 g / (|g| + 1e-8).
  EXPECT_NEAR(p[0], 1.0 - 0.01 * 0.5 / (0.5 + 1e-8), 1e-15);
  EXPECT_NEAR(p[1], -2.0 + 0.01 * 1.0 / (1.0 + 1e-8), 1e-15);
  EXPECT_EQ(p[2], 0.5);
  g << 1.0, 1.0, 2.0;
  deformer_internal::AdamStep(hyper, 2, p, g, m, v);
  // t = 2, element 0: m = 0.9 * 0.05 + 0.1 * 1 = 0.145, v = 0.999 * 0.00025 + 0.001 = 0.00124975,
  // m_hat = 0.145 / 0.19, v_hat = 0.00124975 / 0.001999.
  const double m_hat = 0.145 / 0.19, v_hat = 0.00124975 / (1.0 - 0.999 * 0.999);
  EXPECT_NEAR(p[0], 1.0 - 0.01 * 0.5 / (0.5 + 1e-8) - 0.01 * m_hat / (std::sqrt(v_hat) + 1e-8),
              1e-12);
  EXPECT_NEAR(m[2], 0.2, 1e-15);
  EXPECT_NEAR(v[2], 0.004, 1e-15);
}

TEST(DeformerNetwork, ChecksLayoutAndArchitecture) {
  DeformerArchitecture arch;
  arch.encoder_widths = {64, 0};
  EXPECT_THROW(DeformerNetwork(DeformerLayout{}, arch, 1), InvalidArgument);
  arch = DeformerArchitecture{};
  arch.negative_slope = 1.0;
  try {
    DeformerNetwork net(DeformerLayout{}, arch, 1);
    FAIL();
  } catch (const InvalidArgument& e) {
    EXPECT_STREQ(e.what(), "DeformerArchitecture::negative_slope = 1: must be in [0, 1)");
  }
  DeformerLayout layout;
  layout.num_vertices = 0;
  EXPECT_THROW(DeformerNetwork(layout, DeformerArchitecture{}, 1), InvalidArgument);
  const DeformerNetwork net(DeformerLayout{}, DeformerArchitecture{}, 1);
  EXPECT_EQ(net.layout().input_size(), 320);
  EXPECT_EQ(net.layout().output_size(), 798);
  EXPECT_EQ(net.architecture().LayerSizes(net.layout()),
            (std::vector<int>{320, 256, 128, 64, 16, 64, 128, 256, 798}));
  EXPECT_EQ(net.num_parameters(), 370176 + 1710);  // weights + biases
}

// SUPR-FORMAT.md step 4: f_j = (sin(a/2) n, cos(a/2) - 1), joint-major; then betas, contact.
TEST(DeformerNetwork, PackInputMatchesQuaternionFeatures) {
  const DeformerNetwork net(DeformerLayout{}, DeformerArchitecture{}, 1);
  std::vector<double> pose(39, 0.0);
  pose[0] = std::numbers::pi / 2;           // root: 90 degrees about x
  pose[3 * 4 + 1] = 0.3;                    // joint 4: 0.3 rad about y
  pose[3 * 4 + 2] = -0.4;                   //          and -0.4 about z (angle 0.5)
  const std::vector<double> betas = {0.7};  // the second one is missing: 0
  std::vector<uint8_t> contact(266, 0);
  contact[5] = 1;
  contact[200] = 7;  // nonzero counts as contact
  std::vector<float> input(320, -9.0f);
  net.PackInput(pose, betas, contact, input.data());
  const double s = std::sin(std::numbers::pi / 4);
  EXPECT_NEAR(input[0], s, 1e-6);
  EXPECT_NEAR(input[1], 0.0, 1e-6);
  EXPECT_NEAR(input[2], 0.0, 1e-6);
  EXPECT_NEAR(input[3], std::cos(std::numbers::pi / 4) - 1.0, 1e-6);
  EXPECT_NEAR(input[16 + 1], std::sin(0.25) * 0.6, 1e-6);
  EXPECT_NEAR(input[16 + 2], -std::sin(0.25) * 0.8, 1e-6);
  EXPECT_NEAR(input[16 + 3], std::cos(0.25) - 1.0, 1e-6);
  for (int k = 4; k < 16; ++k) EXPECT_NEAR(input[k], 0.0, 1e-7) << k;  // rest joints
  EXPECT_FLOAT_EQ(input[52], 0.7f);
  EXPECT_EQ(input[53], 0.0f);
  for (int v = 0; v < 266; ++v) {
    EXPECT_EQ(input[54 + v], (v == 5 || v == 200) ? 1.0f : 0.0f) << v;
  }
  EXPECT_THROW(net.PackInput({pose.data(), 38}, betas, contact, input.data()), InvalidArgument);
  EXPECT_THROW(net.PackInput(pose, betas, {contact.data(), 265}, input.data()), InvalidArgument);
}

Eigen::MatrixXf RandomInputs(int rows, int cols, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<float> uniform(-1.0f, 1.0f);
  Eigen::MatrixXf m(rows, cols);
  for (Eigen::Index i = 0; i < m.size(); ++i) m.data()[i] = uniform(rng);
  return m;
}

TEST(DeformerNetwork, BatchedPredictEqualsPerColumnAndAllocatesNothing) {
  const DeformerNetwork net(DeformerLayout{}, DeformerArchitecture{}, 2);
  const int n = 150;  // more than one 64-column block
  const Eigen::MatrixXf inputs = RandomInputs(320, n, 3);
  Eigen::MatrixXf batched(798, n), single(798, 1);
  DeformerWorkspace workspace;
  net.Predict(inputs, batched, workspace);
  const Eigen::Index capacity = workspace.capacity;
  EXPECT_EQ(capacity, 64);
  g_malloc_count = 0;
  g_count_mallocs = true;
  net.Predict(inputs, batched, workspace);
  for (int c = 0; c < n; ++c) net.Predict(inputs.col(c), single, workspace);
  g_count_mallocs = false;
  EXPECT_EQ(g_malloc_count, 0);
  EXPECT_EQ(workspace.capacity, capacity);
  // GEMM and GEMV sum in different orders: equal to 1e-6 of the largest offset (float has 6e-8).
  const float largest = batched.cwiseAbs().maxCoeff();
  EXPECT_GT(largest, 1e-3f);  // the random network does move vertices (by about 1 cm)
  for (int c = 0; c < n; ++c) {
    net.Predict(inputs.col(c), single, workspace);
    EXPECT_LT((batched.col(c) - single).cwiseAbs().maxCoeff(), 1e-6f * largest) << c;
  }
  // PredictOffsets is the same per-frame prediction, V x 3.
  std::vector<double> pose(39, 0.1), betas = {0.5, -0.5};
  std::vector<uint8_t> contact(266, 1);
  Eigen::MatrixXf input(320, 1);
  net.PackInput(pose, betas, contact, input.data());
  net.Predict(input, single, workspace);
  const VertexMatrix offsets = net.PredictOffsets(pose, betas, contact);
  EXPECT_EQ(offsets(7, 1), static_cast<double>(single(3 * 7 + 1, 0)));
  Eigen::MatrixXf wrong(797, n);
  EXPECT_THROW(net.Predict(inputs, wrong, workspace), InvalidArgument);
}

TEST(DeformerNetwork, MaskedOutVerticesNeverMove) {
  DeformerNetwork net(DeformerLayout{}, DeformerArchitecture{}, 4);
  Eigen::VectorXf mask = Eigen::VectorXf::Ones(266);
  mask.tail(40).setZero();  // a leg stub
  net.set_mask(mask);
  const Eigen::MatrixXf inputs = RandomInputs(320, 10, 5);
  Eigen::MatrixXf offsets(798, 10);
  DeformerWorkspace workspace;
  net.Predict(inputs, offsets, workspace);
  EXPECT_EQ(offsets.bottomRows(120).cwiseAbs().maxCoeff(), 0.0f);
  EXPECT_GT(offsets.topRows(678).cwiseAbs().maxCoeff(), 0.0f);
  EXPECT_THROW(net.set_mask(Eigen::VectorXf::Ones(265)), InvalidArgument);
  EXPECT_THROW(net.set_mask(Eigen::VectorXf::Constant(266, 2.0f)), InvalidArgument);
}

SuprModel ModelWithCounts(int num_vertices, int num_joints) {
  SuprModel model;
  model.name = "test-foot";
  model.v_template = VertexMatrix::Zero(num_vertices, 3);
  model.parents.assign(num_joints, 0);
  model.parents[0] = -1;
  return model;
}

TEST(DeformerNetwork, CheckMatchesRefusesOtherVertexOrJointCounts) {
  const DeformerNetwork net(DeformerLayout{}, DeformerArchitecture{}, 1);
  EXPECT_NO_THROW(net.CheckMatches(ModelWithCounts(266, 13), "net.npz"));
  try {
    net.CheckMatches(ModelWithCounts(300, 13), "net.npz");
    FAIL();
  } catch (const InvalidArgument& e) {
    const std::string message = e.what();
    EXPECT_NE(message.find("net.npz: the deformer network has 266 vertices, the model "
                           "'test-foot' has 300"),
              std::string::npos)
        << message;
  }
  try {
    net.CheckMatches(ModelWithCounts(266, 12), "net.npz");
    FAIL();
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("13 joints, the model 'test-foot' has 12"),
              std::string::npos)
        << e.what();
  }
}

class DeformerFileTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::path(FOOTSCAN_BINARY_DIR) / "test_tmp" / "deformer_network_test" /
           ::testing::UnitTest::GetInstance()->current_test_info()->name();
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
  }
  std::string Path(const std::string& name) const { return (dir_ / name).string(); }

  // Copies `from` to `to`, applying `edit` to the (key, array) list.
  void Rewrite(const std::string& from, const std::string& to,
               const std::function<void(std::vector<std::pair<std::string, NpyArray>>&)>& edit) {
    const NpzReader reader(from);
    std::vector<std::pair<std::string, NpyArray>> arrays;
    for (const std::string& key : reader.keys()) arrays.emplace_back(key, reader.Read(key));
    edit(arrays);
    NpzWriter writer;
    for (auto& [key, array] : arrays) writer.Add(key, array);
    writer.Write(to);
  }

  // Loading `path` throws a ParseError naming the file, `key` and containing `expectation`.
  void ExpectParseError(const std::string& path, const std::string& key,
                        const std::string& expectation) {
    try {
      DeformerNetwork::Load(path);
      ADD_FAILURE() << "no error for " << key;
    } catch (const ParseError& e) {
      EXPECT_EQ(e.file(), path);
      EXPECT_EQ(e.field(), key) << e.what();
      EXPECT_NE(std::string(e.what()).find(expectation), std::string::npos) << e.what();
    }
  }

  std::filesystem::path dir_;
};

TEST_F(DeformerFileTest, SaveLoadRoundTripGivesIdenticalPredictions) {
  DeformerNetwork net(DeformerLayout{}, DeformerArchitecture{{48, 32}, 16, {32}, 0.2}, 8);
  Eigen::VectorXf mask = Eigen::VectorXf::Ones(266);
  mask.head(10).setZero();
  net.set_mask(mask);
  Eigen::VectorXf shift = RandomInputs(320, 1, 9).col(0);
  Eigen::VectorXf scale = RandomInputs(320, 1, 10).col(0).cwiseAbs().array() + 0.5f;
  net.set_input_normalization(shift, scale);
  net.Save(Path("net.npz"));
  const DeformerNetwork loaded = DeformerNetwork::Load(Path("net.npz"));
  EXPECT_EQ(loaded.layout(), net.layout());
  EXPECT_EQ(loaded.architecture(), net.architecture());
  EXPECT_EQ(loaded.mask(), net.mask());
  EXPECT_EQ(loaded.input_scale(), net.input_scale());
  const Eigen::MatrixXf inputs = RandomInputs(320, 20, 11);
  Eigen::MatrixXf a(798, 20), b(798, 20);
  DeformerWorkspace workspace;
  net.Predict(inputs, a, workspace);
  DeformerWorkspace other;
  loaded.Predict(inputs, b, other);
  EXPECT_EQ(a, b);  // bit-identical
  loaded.Save(Path("again.npz"));
  std::ifstream f1(Path("net.npz"), std::ios::binary), f2(Path("again.npz"), std::ios::binary);
  const std::string bytes1((std::istreambuf_iterator<char>(f1)), {});
  const std::string bytes2((std::istreambuf_iterator<char>(f2)), {});
  EXPECT_EQ(bytes1, bytes2);
}

TEST_F(DeformerFileTest, CorruptFilesGiveParseErrorsNamingTheKey) {
  const DeformerNetwork net(DeformerLayout{}, DeformerArchitecture{{32}, 16, {32}, 0.1}, 8);
  const std::string good = Path("good.npz"), bad = Path("bad.npz");
  net.Save(good);
  auto replace = [&](const std::string& key, NpyArray array) {
    Rewrite(good, bad, [&](auto& arrays) {
      for (auto& [k, a] : arrays) {
        if (k == key) a = array;
      }
    });
  };
  Rewrite(good, bad,
          [](auto& arrays) { std::erase_if(arrays, [](auto& p) { return p.first == "W_1"; }); });
  ExpectParseError(bad, "W_1", "missing key");
  const std::vector<double> zeros(32 * 320, 0.0);
  replace("W_0", NpyArray::FromDoubles({320, 32}, zeros));
  ExpectParseError(bad, "W_0", "shape (320, 32), expected (32, 320)");
  std::vector<double> bias(16, 0.0);
  bias[3] = std::nan("");
  replace("b_1", NpyArray::FromDoubles({16}, bias));
  ExpectParseError(bad, "b_1", "element 3 is nan, expected a finite");
  const std::vector<double> mask(200, 1.0);
  replace("mask", NpyArray::FromDoubles({200}, mask));
  ExpectParseError(bad, "mask", "shape (200,), expected (266,)");
  const std::vector<int32_t> layout = {13, 2, 200};  // counts inconsistent with the weights
  replace("layout", NpyArray::FromInt32s({3}, layout));
  ExpectParseError(bad, "mask", "expected (200,)");
  replace("format", deformer_internal::StringArray("footscan-fit"));
  ExpectParseError(bad, "format", "expected \"footscan-deformer\"");
  const std::vector<int32_t> version = {2};
  replace("version", NpyArray::FromInt32s({1}, version));
  ExpectParseError(bad, "version", "expected [1]");
  const std::vector<int32_t> widths = {32, -4};
  replace("encoder_widths", NpyArray::FromInt32s({2}, widths));
  ExpectParseError(bad, "encoder_widths[1]", "expected a count in [1, 100000]");
  Rewrite(good, bad,
          [&](auto& arrays) { arrays.emplace_back("W_4", NpyArray::FromDoubles({16}, bias)); });
  ExpectParseError(bad, "W_4", "unexpected key");
  EXPECT_THROW(DeformerNetwork::Load(Path("missing.npz")), Error);
}

}  // namespace
}  // namespace footscan
