// A synthetic deformer training set with a known answer, for tests and the benchmark: groups
// ("sequences") of a foot rocking heel to toe, whose contact region and offsets are smooth,
// known functions of the rocking phase, the ankle pitch and the first beta. It exercises the
// network and the training loop without the simulator; the real training set comes from fitted
// sequences (footscan train-deformer).
#pragma once

#include "fitting/deformer_training.h"

#include <cstdint>

namespace footscan {

struct SyntheticDeformerOptions {
  DeformerLayout layout;        // counts of the generated inputs and targets
  int num_groups = 8;           // sequences, >= 1
  int samples_per_group = 60;   // frames per sequence, >= 1
  double max_offset_m = 0.006;  // sole compression at full pressure, metres, > 0
  double noise_m = 0.0;         // Gaussian noise added to the targets, metres, >= 0
  uint64_t seed = 7;            // per-group betas, phases and small joint angles
  void Check() const;
};

// Frame k of group g: rocking phase s = 0.5 + 0.45 sin(2 pi k / samples_per_group + phase_g);
// joint 1 (ankle) pitches by 0.4 (s - 0.5) rad about x, the other joints keep small per-group
// angles; vertex v sits at (u_v, w_v) in [0,1]^2 (low-discrepancy) and presses on the ground
// with pressure p_v = max(0, 1 - |u_v - s| / 0.3) when w_v < 0.6 (contact label p_v > 0).
// Offsets (model frame, y up): (0.25 p_v pitch, -p_v (1 + 0.15 beta_0), 0.3 p_v pitch)
// times max_offset_m, plus noise.
DeformerDataset MakeSyntheticDeformerDataset(const SyntheticDeformerOptions& options);

}  // namespace footscan
