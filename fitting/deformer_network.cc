#include "fitting/deformer_network.h"

#include "core/error.h"
#include "core/options.h"
#include "fitting/deformer_internal.h"
#include "fitting/supr_forward.h"

#include <fmt/format.h>

#include <cmath>
#include <random>

namespace footscan {

using deformer_internal::kPredictColumnBlock;

void DeformerLayout::Check() const {
  OptionChecker check("DeformerLayout");
  check.InRange("num_joints", num_joints, 1, 1000000);
  check.InRange("num_shape", num_shape, 0, 1000000);
  check.InRange("num_vertices", num_vertices, 1, 1000000);
}

void DeformerArchitecture::Check() const {
  OptionChecker check("DeformerArchitecture");
  for (size_t i = 0; i < encoder_widths.size(); ++i) {
    check.InRange(fmt::format("encoder_widths[{}]", i), encoder_widths[i], 1, 100000);
  }
  check.InRange("latent_size", latent_size, 1, 100000);
  for (size_t i = 0; i < decoder_widths.size(); ++i) {
    check.InRange(fmt::format("decoder_widths[{}]", i), decoder_widths[i], 1, 100000);
  }
  check.That("negative_slope", negative_slope, negative_slope >= 0.0 && negative_slope < 1.0,
             "must be in [0, 1)");
}

std::vector<int> DeformerArchitecture::LayerSizes(const DeformerLayout& layout) const {
  std::vector<int> sizes = {layout.input_size()};
  sizes.insert(sizes.end(), encoder_widths.begin(), encoder_widths.end());
  sizes.push_back(latent_size);
  sizes.insert(sizes.end(), decoder_widths.begin(), decoder_widths.end());
  sizes.push_back(layout.output_size());
  return sizes;
}

DeformerNetwork::DeformerNetwork(const DeformerLayout& layout,
                                 const DeformerArchitecture& architecture, uint64_t seed)
    : layout_(layout), architecture_(architecture) {
  layout_.Check();
  architecture_.Check();
  const std::vector<int> sizes = architecture_.LayerSizes(layout_);
  std::mt19937_64 rng(seed);
  const int num_layers = architecture_.num_layers();
  const double slope = architecture_.negative_slope;
  layers_.resize(num_layers);
  for (int l = 0; l < num_layers; ++l) {
    // He et al. 2015 (Eq. 15 with LeakyReLU): std = sqrt(2 / ((1 + a^2) fan_in)); the linear
    // output layer keeps unit gain, std = sqrt(1 / fan_in).
    const bool activated = l + 1 < num_layers;
    const double gain = activated ? 2.0 / (1.0 + slope * slope) : 1.0;
    std::normal_distribution<double> normal(0.0, std::sqrt(gain / sizes[l]));
    DeformerLayer& layer = layers_[l];
    layer.weight.resize(sizes[l + 1], sizes[l]);
    for (Eigen::Index i = 0; i < layer.weight.size(); ++i) {
      layer.weight.data()[i] = static_cast<float>(normal(rng));
    }
    layer.bias.setZero(sizes[l + 1]);
  }
  mask_.setOnes(layout_.num_vertices);
  input_shift_.setZero(layout_.input_size());
  input_scale_.setOnes(layout_.input_size());
  UpdateRowScale();
}

void DeformerNetwork::CheckMatches(const SuprModel& model, const std::string& what) const {
  if (model.num_vertices() != layout_.num_vertices) {
    throw InvalidArgument(fmt::format(
        "{}: the deformer network has {} vertices, the model '{}' has {}; train a network for "
        "this model (footscan train-deformer) or pass the model it was trained for",
        what, layout_.num_vertices, model.name, model.num_vertices()));
  }
  if (model.num_joints() != layout_.num_joints) {
    throw InvalidArgument(fmt::format(
        "{}: the deformer network has {} joints, the model '{}' has {}; train a network for "
        "this model (footscan train-deformer) or pass the model it was trained for",
        what, layout_.num_joints, model.name, model.num_joints()));
  }
}

void DeformerNetwork::set_mask(const Eigen::VectorXf& mask) {
  if (mask.size() != layout_.num_vertices) {
    throw InvalidArgument(
        fmt::format("DeformerNetwork::set_mask: {} values, expected one per "
                    "vertex ({})",
                    mask.size(), layout_.num_vertices));
  }
  for (Eigen::Index v = 0; v < mask.size(); ++v) {
    if (!(mask[v] >= 0.0f && mask[v] <= 1.0f)) {
      throw InvalidArgument(fmt::format(
          "DeformerNetwork::set_mask: mask[{}] = {}, expected a value in [0, 1]", v, mask[v]));
    }
  }
  mask_ = mask;
  UpdateRowScale();
}

void DeformerNetwork::set_input_normalization(const Eigen::VectorXf& shift,
                                              const Eigen::VectorXf& scale) {
  const int n = layout_.input_size();
  if (shift.size() != n || scale.size() != n) {
    throw InvalidArgument(
        fmt::format("DeformerNetwork::set_input_normalization: {} shifts and "
                    "{} scales, expected {} each (the input size)",
                    shift.size(), scale.size(), n));
  }
  for (int i = 0; i < n; ++i) {
    if (!std::isfinite(shift[i]) || !std::isfinite(scale[i]) || !(scale[i] > 0.0f)) {
      throw InvalidArgument(
          fmt::format("DeformerNetwork::set_input_normalization: input {} has "
                      "shift {} and scale {}, expected finite values and a "
                      "scale > 0",
                      i, shift[i], scale[i]));
    }
  }
  input_shift_ = shift;
  input_scale_ = scale;
}

void DeformerNetwork::UpdateRowScale() {
  output_row_scale_.resize(layout_.output_size());
  for (int v = 0; v < layout_.num_vertices; ++v) {
    output_row_scale_.segment<3>(3 * v).setConstant(output_scale_m_ * mask_[v]);
  }
}

long DeformerNetwork::num_parameters() const {
  long count = 0;
  for (const DeformerLayer& layer : layers_) count += layer.weight.size() + layer.bias.size();
  return count;
}

void DeformerNetwork::PackInput(std::span<const double> pose_axis_angle,
                                std::span<const double> betas, std::span<const uint8_t> contact,
                                float* input) const {
  const int nj = layout_.num_joints, nv = layout_.num_vertices;
  if (static_cast<int>(pose_axis_angle.size()) != 3 * nj) {
    throw InvalidArgument(
        fmt::format("DeformerNetwork::PackInput: pose has {} values, the "
                    "network needs 3 x {} joints",
                    pose_axis_angle.size(), nj));
  }
  if (static_cast<int>(contact.size()) != nv) {
    throw InvalidArgument(
        fmt::format("DeformerNetwork::PackInput: contact has {} labels, the "
                    "network needs one per vertex ({})",
                    contact.size(), nv));
  }
  double rotation[9], features[4];
  for (int j = 0; j < nj; ++j) {
    SuprJointRotation(pose_axis_angle.data() + 3 * j, rotation, features);
    for (int k = 0; k < 4; ++k) input[4 * j + k] = static_cast<float>(features[k]);
  }
  float* shape = input + layout_.shape_offset();
  for (int b = 0; b < layout_.num_shape; ++b) {
    shape[b] = b < static_cast<int>(betas.size()) ? static_cast<float>(betas[b]) : 0.0f;
  }
  float* labels = input + layout_.contact_offset();
  for (int v = 0; v < nv; ++v) labels[v] = contact[v] != 0 ? 1.0f : 0.0f;
}

void DeformerNetwork::Predict(const Eigen::Ref<const Eigen::MatrixXf>& inputs,
                              Eigen::Ref<Eigen::MatrixXf> offsets,
                              DeformerWorkspace& workspace) const {
  const Eigen::Index n = inputs.cols();
  if (inputs.rows() != layout_.input_size() || offsets.rows() != layout_.output_size() ||
      offsets.cols() != n) {
    throw InvalidArgument(
        fmt::format("DeformerNetwork::Predict: inputs {} x {} and offsets {} x "
                    "{}, expected {} x N and {} x N",
                    inputs.rows(), n, offsets.rows(), offsets.cols(), layout_.input_size(),
                    layout_.output_size()));
  }
  const Eigen::Index block = std::min<Eigen::Index>(n, kPredictColumnBlock);
  const size_t num_layers = layers_.size();
  if (workspace.capacity < block || workspace.activations.size() != num_layers ||
      workspace.input.rows() != layout_.input_size()) {
    workspace.capacity = std::max(workspace.capacity, block);
    workspace.input.resize(layout_.input_size(), workspace.capacity);
    workspace.activations.resize(num_layers);
    for (size_t l = 0; l < num_layers; ++l) {
      workspace.activations[l].resize(layers_[l].weight.rows(), workspace.capacity);
    }
  }
  const double slope = architecture_.negative_slope;
  for (Eigen::Index c = 0; c < n; c += block) {
    const Eigen::Index nc = std::min(block, n - c);
    auto x = workspace.input.leftCols(nc);
    x.array() = (inputs.middleCols(c, nc).array().colwise() - input_shift_.array()).colwise() *
                input_scale_.array();
    for (size_t l = 0; l < num_layers; ++l) {
      auto y = workspace.activations[l].leftCols(nc);
      const DeformerLayer& layer = layers_[l];
      if (l == 0) {
        deformer_internal::LinearForward(layer.weight, layer.bias, x, y);
      } else {
        deformer_internal::LinearForward(layer.weight, layer.bias,
                                         workspace.activations[l - 1].leftCols(nc), y);
      }
      if (l + 1 < num_layers) deformer_internal::LeakyReluForward(y, slope);
    }
    offsets.middleCols(c, nc).array() =
        workspace.activations.back().leftCols(nc).array().colwise() * output_row_scale_.array();
  }
}

VertexMatrix DeformerNetwork::PredictOffsets(std::span<const double> pose_axis_angle,
                                             std::span<const double> betas,
                                             std::span<const uint8_t> contact) const {
  Eigen::MatrixXf input(layout_.input_size(), 1);
  PackInput(pose_axis_angle, betas, contact, input.data());
  Eigen::MatrixXf offsets(layout_.output_size(), 1);
  DeformerWorkspace workspace;
  Predict(input, offsets, workspace);
  VertexMatrix result(layout_.num_vertices, 3);
  for (int v = 0; v < layout_.num_vertices; ++v) {
    for (int a = 0; a < 3; ++a) result(v, a) = offsets(3 * v + a, 0);
  }
  return result;
}

}  // namespace footscan
