// Test helper shared by the deformer-stage tests: a network whose output is a fixed offset field.
#pragma once

#include <memory>

#include "core/mesh.h"
#include "fitting/deformer_network.h"
#include "fitting/supr_model.h"

namespace footscan {

// Zero weights, the field (V x 3, metres) in the last layer's bias: the deformer stage's inputs
// and plumbing without training.
inline std::shared_ptr<const DeformerNetwork> ConstantNetwork(const SuprModel& model,
                                                              const VertexMatrix& offsets_m) {
  DeformerLayout layout;
  layout.num_joints = model.num_joints();
  layout.num_vertices = model.num_vertices();
  DeformerArchitecture architecture;
  architecture.encoder_widths = {8};
  architecture.decoder_widths = {8};
  auto network = std::make_shared<DeformerNetwork>(layout, architecture, 1);
  for (DeformerLayer& layer : network->layers()) {
    layer.weight.setZero();
    layer.bias.setZero();
  }
  for (int v = 0; v < offsets_m.rows(); ++v) {
    for (int c = 0; c < 3; ++c) {
      network->layers().back().bias[3 * v + c] =
          static_cast<float>(offsets_m(v, c) / network->output_scale_m());
    }
  }
  return network;
}

}  // namespace footscan
