// Internal to the deformation network (deformer_network.cc, deformer_training*.cc and their
// tests): the layer math of the multilayer perceptron, templated on the scalar so that the
// gradient tests run it in double while inference and training use float, and the checked
// .npz helpers shared by the weights and dataset files.
//
// Notation, batch-major in columns: X (in x n), Y = W X + b 1^T (out x n). Backprop per layer
// (e.g. Goodfellow et al., Deep Learning, 6.5): dW = dY X^T, db = dY 1, dX = W^T dY;
// LeakyReLU y = max(x, a x) for 0 <= a < 1, dx = dy where y > 0, a dy elsewhere.
#pragma once

#include "fitting/npz.h"

#include <Eigen/Core>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

namespace footscan::deformer_internal {

template <typename S>
using Matrix = Eigen::Matrix<S, Eigen::Dynamic, Eigen::Dynamic>;
template <typename S>
using Vector = Eigen::Matrix<S, Eigen::Dynamic, 1>;

// Rows per sub-product: keeps each Eigen GEMM's packed blocks (rows x depth floats for depths
// up to 320) under Eigen's 128 KiB stack-allocation limit, so products never touch the heap.
constexpr int kProductRowBlock = 96;
// Columns per pass through the layers in inference (bounds the workspace and the packed
// right-hand side of the same products).
constexpr int kPredictColumnBlock = 64;

// Y = W X + b 1^T, the product computed in row blocks (see kProductRowBlock).
template <typename S, typename XType, typename YType>
void LinearForward(const Matrix<S>& weight, const Vector<S>& bias, const XType& x, YType&& y) {
  const Eigen::Index rows = weight.rows();
  for (Eigen::Index r = 0; r < rows; r += kProductRowBlock) {
    const Eigen::Index h = std::min<Eigen::Index>(kProductRowBlock, rows - r);
    y.middleRows(r, h).noalias() = weight.middleRows(r, h) * x;
  }
  y.colwise() += bias;
}

// dW += dY X^T, db += dY 1.
template <typename S, typename XType, typename DyType>
void LinearBackwardParams(const XType& x, const DyType& dy, Matrix<S>& d_weight,
                          Vector<S>& d_bias) {
  d_weight.noalias() += dy * x.transpose();
  d_bias.noalias() += dy.rowwise().sum();
}

// dX = W^T dY.
template <typename S, typename DyType, typename DxType>
void LinearBackwardInput(const Matrix<S>& weight, const DyType& dy, DxType&& dx) {
  dx.noalias() = weight.transpose() * dy;
}

// In place: y = max(x, a x).
template <typename YType>
void LeakyReluForward(YType&& y, double slope) {
  using S = typename std::decay_t<YType>::Scalar;
  y = y.cwiseMax(static_cast<S>(slope) * y);
}

// In place: dy *= 1 where the layer output y > 0, slope elsewhere (y and x share their sign).
template <typename YType, typename DyType>
void LeakyReluBackward(const YType& y, DyType&& dy, double slope) {
  using S = typename std::decay_t<DyType>::Scalar;
  dy = (y.array() > S(0)).select(dy, static_cast<S>(slope) * dy);
}

// The masked loss: sum over columns n and rows r with row_mask_r > 0 of
// (row_mask_r * O_rn - T_rn)^2, divided by `normalizer` (samples x masked vertices, so that
// the loss is the mean squared vertex error). Writes dL/dO into `grad` (same shape as O) when
// not null; rows with a zero mask get a zero gradient.
template <typename S, typename OType, typename TType>
S MaskedSquaredError(const OType& output, const TType& target, const Vector<S>& row_mask,
                     S normalizer, Matrix<S>* grad) {
  S sum = S(0);
  if (grad != nullptr) grad->resize(output.rows(), output.cols());
  for (Eigen::Index n = 0; n < output.cols(); ++n) {
    for (Eigen::Index r = 0; r < output.rows(); ++r) {
      const S m = row_mask[r];
      const S e = m > S(0) ? m * output(r, n) - target(r, n) : S(0);
      sum += e * e;
      if (grad != nullptr) (*grad)(r, n) = S(2) * m * e / normalizer;
    }
  }
  return sum / normalizer;
}

// Parameters of the whole perceptron in scalar S.
template <typename S>
struct MlpLayers {
  std::vector<Matrix<S>> weights;  // out x in per layer
  std::vector<Vector<S>> biases;
  void SetZeroLike(const MlpLayers& other) {
    weights.resize(other.weights.size());
    biases.resize(other.biases.size());
    for (size_t l = 0; l < weights.size(); ++l) {
      weights[l].setZero(other.weights[l].rows(), other.weights[l].cols());
      biases[l].setZero(other.biases[l].size());
    }
  }
};

// Scratch of MlpLossAndGradient: the outputs of every layer and the back-propagated deltas.
template <typename S>
struct MlpScratch {
  std::vector<Matrix<S>> outputs;
  Matrix<S> delta;
  Matrix<S> delta_previous;
};

// Forward pass of the perceptron on normalised inputs X (in x n); outputs[l] is layer l's
// activation (LeakyReLU on all layers but the last, which is linear).
template <typename S>
void MlpForward(const MlpLayers<S>& layers, double slope, const Matrix<S>& x,
                MlpScratch<S>& scratch) {
  const size_t num_layers = layers.weights.size();
  scratch.outputs.resize(num_layers);
  for (size_t l = 0; l < num_layers; ++l) {
    Matrix<S>& y = scratch.outputs[l];
    y.resize(layers.weights[l].rows(), x.cols());
    LinearForward(layers.weights[l], layers.biases[l], l == 0 ? x : scratch.outputs[l - 1], y);
    if (l + 1 < num_layers) LeakyReluForward(y, slope);
  }
}

// Loss (MaskedSquaredError of the last layer's output against T) of the columns X, and its
// gradient with respect to every parameter added to `grads` (which must be sized like layers).
template <typename S>
S MlpLossAndGradient(const MlpLayers<S>& layers, double slope, const Matrix<S>& x,
                     const Matrix<S>& target, const Vector<S>& row_mask, S normalizer,
                     MlpLayers<S>& grads, MlpScratch<S>& scratch) {
  MlpForward(layers, slope, x, scratch);
  const int num_layers = static_cast<int>(layers.weights.size());
  const S loss =
      MaskedSquaredError(scratch.outputs.back(), target, row_mask, normalizer, &scratch.delta);
  for (int l = num_layers - 1; l >= 0; --l) {
    const Matrix<S>& input = l == 0 ? x : scratch.outputs[l - 1];
    LinearBackwardParams(input, scratch.delta, grads.weights[l], grads.biases[l]);
    if (l == 0) break;
    scratch.delta_previous.resize(input.rows(), input.cols());
    LinearBackwardInput(layers.weights[l], scratch.delta, scratch.delta_previous);
    LeakyReluBackward(scratch.outputs[l - 1], scratch.delta_previous, slope);
    std::swap(scratch.delta, scratch.delta_previous);
  }
  return loss;
}

// Adam (Kingma & Ba 2015, Algorithm 1) on one parameter array, step t >= 1:
// m = b1 m + (1 - b1) g;  v = b2 v + (1 - b2) g^2;
// p -= alpha (m / (1 - b1^t)) / (sqrt(v / (1 - b2^t)) + eps).
struct AdamHyper {
  double learning_rate = 1e-3;
  double beta1 = 0.9;
  double beta2 = 0.999;
  double epsilon = 1e-8;
};

template <typename P, typename G, typename M>
void AdamStep(const AdamHyper& hyper, long t, P&& param, const G& grad, M& m, M& v) {
  using S = typename std::decay_t<P>::Scalar;
  const S b1 = static_cast<S>(hyper.beta1), b2 = static_cast<S>(hyper.beta2);
  const S c1 = static_cast<S>(1.0 - std::pow(hyper.beta1, static_cast<double>(t)));
  const S c2 = static_cast<S>(1.0 - std::pow(hyper.beta2, static_cast<double>(t)));
  const S alpha = static_cast<S>(hyper.learning_rate), eps = static_cast<S>(hyper.epsilon);
  m.array() = b1 * m.array() + (S(1) - b1) * grad.array();
  v.array() = b2 * v.array() + (S(1) - b2) * grad.array().square();
  param.array() -= alpha * (m.array() / c1) / ((v.array() / c2).sqrt() + eps);
}

// --- .npz helpers (deformer_network_io.cc) ---

// A float32 array of the given shape from column-major float data read as C order
// (a column-major rows x cols matrix is the C-order array (cols, rows)).
NpyArray FloatArray(std::vector<int64_t> shape, const float* data);
NpyArray Int32Array(std::vector<int64_t> shape, const std::vector<int32_t>& values);
NpyArray StringArray(const std::string& text);

// Reads keys of one file with checks whose ParseError names the file, the key and what was
// expected (presence, dtype, shape, finite values).
class CheckedNpz {
 public:
  explicit CheckedNpz(const std::string& path, const std::string& what);
  const std::string& file() const { return file_; }
  bool Has(const std::string& key) const { return npz_.Has(key); }
  // Any float dtype, exactly `shape`, finite; converted to float in C order.
  std::vector<float> Floats(const std::string& key, const std::vector<int64_t>& shape) const;
  // An integer array with `rank` dimensions (shape returned through `shape`).
  std::vector<int64_t> Ints(const std::string& key, int rank, std::vector<int64_t>* shape) const;
  // A float scalar or 1-element array, finite.
  double Scalar(const std::string& key) const;
  std::string String(const std::string& key) const;  // a uint8 byte array
  // Throws unless `format` and `version` hold the expected values.
  void CheckFormat(const std::string& format, int version) const;
  [[noreturn]] void Fail(const std::string& key, const std::string& expectation) const;

 private:
  NpyArray Get(const std::string& key) const;

  NpzReader npz_;
  std::string file_;
  std::string what_;  // "deformer network", "deformer dataset": named in missing-key errors
};

}  // namespace footscan::deformer_internal
