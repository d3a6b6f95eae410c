// Seeds of the deformer fuzz targets, from the project's own writers: a tiny network (2
// vertices, 1 joint, 1 shape coefficient, one hidden layer each side) saved with
// DeformerNetwork::Save, and a 3-sample dataset of its layout saved with WriteDeformerDataset.
// Used by make_fuzz_seeds.
#pragma once

#include <filesystem>
#include <functional>
#include <string>

#include "fitting/deformer_training.h"

namespace footscan::fuzz {

// Calls put(target, seed name, file) for every seed file it writes under `scratch`.
inline void WriteDeformerSeeds(
    const std::filesystem::path& scratch,
    const std::function<void(const std::string&, const std::string&, const std::filesystem::path&)>&
        put) {
  DeformerLayout layout;
  layout.num_joints = 1;
  layout.num_shape = 1;
  layout.num_vertices = 2;
  DeformerArchitecture architecture;
  architecture.encoder_widths = {3};
  architecture.latent_size = 2;
  architecture.decoder_widths = {3};
  const DeformerNetwork net(layout, architecture, /*seed=*/7);
  const std::filesystem::path file = scratch / "deformer.npz";
  net.Save(file.string());
  put("deformer_network_fuzz", "tiny.npz", file);
  put("npz_fuzz", "tiny_deformer.npz", file);

  DeformerDataset data;
  data.layout = layout;
  data.inputs = Eigen::MatrixXf::Constant(layout.input_size(), 3, 0.5f);
  data.targets = Eigen::MatrixXf::Constant(layout.output_size(), 3, 1e-3f);
  data.groups = {0, 0, 1};
  data.group_names = {"subject-1/rocking", "subject-2/walking"};
  const std::filesystem::path dataset = scratch / "train.npz";
  WriteDeformerDataset(dataset.string(), data);
  put("deformer_dataset_fuzz", "tiny.npz", dataset);
}

}  // namespace footscan::fuzz
