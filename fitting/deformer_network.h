// The contact-conditioned foot deformation network B_F(theta_foot, beta_foot, c) of the SUPR
// paper (section 3.3, Eq. 6): T'_p = T_p + m ⊙ B_F(...), offsets added in the rest-pose space
// before skinning. A multilayer perceptron: the 320-d input (52 quaternion pose features, the
// first 2 betas, 266 contact labels; SUPR-FORMAT.md) is normalised, encoded by fully connected
// layers with LeakyReLU (slope 0.1) down to a 16-d latent and decoded by fully connected layers
// (LeakyReLU on the hidden ones, linear output) to 3V offsets, which are scaled to metres and
// multiplied by the vertex mask m.
//
// Inference is float, batched (one GEMM per layer over the batch, a column per frame) and
// allocation-free once the caller's DeformerWorkspace has seen the batch size. Training is in
// deformer_training.h; the weights file format in docs/deformer-network.md.
//
//   DeformerNetwork net = DeformerNetwork::Load("deformer.npz");
//   net.CheckMatches(model, "deformer.npz");
//   VertexMatrix offsets = net.PredictOffsets(pose, betas, contact);  // V x 3, metres
#pragma once

#include "core/mesh.h"
#include "fitting/supr_model.h"

#include <Eigen/Core>

#include <cstdint>
#include <span>
#include <string>
#include <vector>

namespace footscan {

// What the network's input and output mean.
struct DeformerLayout {
  int num_joints = 13;     // pose features: 4 per joint (SUPR-FORMAT.md step 4), joint-major
  int num_shape = 2;       // the first betas
  int num_vertices = 266;  // contact labels (one per model vertex) and offsets (3 per vertex)
  int input_size() const { return 4 * num_joints + num_shape + num_vertices; }  // 320
  int output_size() const { return 3 * num_vertices; }                          // x0,y0,z0,x1,...
  // Offsets of the three input blocks inside an input column.
  int shape_offset() const { return 4 * num_joints; }
  int contact_offset() const { return 4 * num_joints + num_shape; }

  bool operator==(const DeformerLayout&) const = default;
  void Check() const;  // all counts >= 1 (num_shape >= 0), at most 1e6
};

// Layer widths; the defaults and the reason for them are in docs/deformer-network.md.
struct DeformerArchitecture {
  std::vector<int> encoder_widths = {256, 128, 64};  // hidden layers after the input, >= 1 each
  int latent_size = 16;                              // the latent code, >= 1
  std::vector<int> decoder_widths = {64, 128, 256};  // hidden layers after the latent, >= 1 each
  double negative_slope = 0.1;                       // LeakyReLU slope for x < 0, in [0, 1)
  void Check() const;

  // Widths from the input to the output: input, encoder..., latent, decoder..., output.
  std::vector<int> LayerSizes(const DeformerLayout& layout) const;
  int num_layers() const {  // fully connected layers (weight matrices)
    return static_cast<int>(encoder_widths.size() + decoder_widths.size()) + 2;
  }
  bool operator==(const DeformerArchitecture&) const = default;
};

// One fully connected layer y = W x + b; all but the last are followed by LeakyReLU.
struct DeformerLayer {
  Eigen::MatrixXf weight;  // out x in
  Eigen::VectorXf bias;    // out
};

// Per-thread scratch of Predict: the normalised input and one activation matrix per layer,
// each with `capacity` columns. Grows on the first batch larger than its capacity, then is
// reused without allocation.
struct DeformerWorkspace {
  Eigen::MatrixXf input;                     // input_size x capacity
  std::vector<Eigen::MatrixXf> activations;  // per layer: out x capacity
  Eigen::Index capacity = 0;                 // columns the buffers hold
};

class DeformerNetwork {
 public:
  // Random initialisation (He-normal for LeakyReLU layers, seeded std::mt19937_64), zero
  // biases, identity input normalisation, mask all 1. Checks layout and architecture.
  DeformerNetwork(const DeformerLayout& layout, const DeformerArchitecture& architecture,
                  uint64_t seed);

  // Reads a weights file (.npz, docs/deformer-network.md). ParseError naming the file, the key
  // and the expectation for a missing key, a wrong shape or dtype, NaN/Inf, inconsistent counts
  // or an unknown format/version.
  static DeformerNetwork Load(const std::string& path);
  // Writes the weights file (.npz, atomic, byte-identical for identical networks).
  void Save(const std::string& path) const;

  // Throws InvalidArgument naming `what` (e.g. the file) and both counts when the network's
  // vertex or joint count differs from the model's.
  void CheckMatches(const SuprModel& model, const std::string& what) const;

  const DeformerLayout& layout() const { return layout_; }
  const DeformerArchitecture& architecture() const { return architecture_; }
  // V: 1 = foot vertex deformed, 0 = never (leg stub); default all 1. Values in [0, 1].
  const Eigen::VectorXf& mask() const { return mask_; }
  void set_mask(const Eigen::VectorXf& mask);  // InvalidArgument for a wrong size or range

  // One frame's input column: the pose features of the J joints from their axis-angle pose
  // (3J values, root first), the first num_shape betas (missing ones are 0), the contact vector
  // (V values, nonzero = 1). `input` has input_size() floats. InvalidArgument for wrong sizes.
  void PackInput(std::span<const double> pose_axis_angle, std::span<const double> betas,
                 std::span<const uint8_t> contact, float* input) const;

  // Batched inference: inputs is input_size x N (a column per frame); offsets output_size x N,
  // metres, in the model's rest-pose frame, already multiplied by the mask. No heap allocation
  // once the workspace has seen a batch of N columns. Single-threaded; const and thread-safe
  // with one workspace per thread.
  void Predict(const Eigen::Ref<const Eigen::MatrixXf>& inputs, Eigen::Ref<Eigen::MatrixXf> offsets,
               DeformerWorkspace& workspace) const;
  // One frame: V x 3 rest-pose offsets (metres, double). Allocates.
  VertexMatrix PredictOffsets(std::span<const double> pose_axis_angle,
                              std::span<const double> betas,
                              std::span<const uint8_t> contact) const;

  // --- Parameters (training, tests) ---
  // The network computes offsets_m = output_scale * mask ⊙ (W_L h + b_L) from the normalised
  // input (x - input_shift) ⊙ input_scale.
  std::vector<DeformerLayer>& layers() { return layers_; }
  const std::vector<DeformerLayer>& layers() const { return layers_; }
  const Eigen::VectorXf& input_shift() const { return input_shift_; }
  const Eigen::VectorXf& input_scale() const { return input_scale_; }
  // InvalidArgument for wrong sizes or non-finite values (scale must be > 0).
  void set_input_normalization(const Eigen::VectorXf& shift, const Eigen::VectorXf& scale);
  float output_scale_m() const { return output_scale_m_; }  // metres per network output unit
  // 3V: output_scale * mask per output row (what Predict multiplies the last layer by).
  const Eigen::VectorXf& output_row_scale() const { return output_row_scale_; }
  long num_parameters() const;

 private:
  void UpdateRowScale();

  DeformerLayout layout_;
  DeformerArchitecture architecture_;
  std::vector<DeformerLayer> layers_;
  Eigen::VectorXf mask_;
  Eigen::VectorXf input_shift_;
  Eigen::VectorXf input_scale_;
  float output_scale_m_ = 1e-3f;  // the network works in millimetres
  Eigen::VectorXf output_row_scale_;
};

}  // namespace footscan
