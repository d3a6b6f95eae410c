// Rig layouts of the simulator: the parametric lab rig of calib/rig_layout.h (cameras, glass)
// plus the speckle projectors of the renderer (sim/projector.h). With default options the rig
// is the canonical "lab" rig of ARCHITECTURE.md, MakeExampleLabRig().
#pragma once

#include "calib/rig.h"
#include "calib/rig_layout.h"
#include "sim/projector.h"

#include <Eigen/Core>

#include <cstdint>
#include <string>
#include <vector>

namespace footscan {

struct RigLayoutOptions : LabRigOptions {
  // Speckle projectors.
  int above_projectors = 2;                // >= 0, between the pods, above the foot
  int below_projectors = 1;                // >= 0, under the glass, looking up
  double projector_distance_m = 0.45;      // above: distance to the target, metres, > 0
  double projector_elevation_rad = 0.9;    // above: elevation, radians in (0, pi/2]
  double projector_fov_rad = 0.75;         // horizontal field of view, radians in (0, 3)
  int projector_width = 1280;              // pattern pixels, > 0
  int projector_height = 1024;             // pattern pixels, > 0
  double projector_dots_per_pixel = 0.05;  // dot density, (0, 1]
  double projector_dot_sigma_px = 1.0;     // dot radius, pattern px, > 0
  double projector_irradiance = 1.0;       // at the reference distance, >= 0
  uint64_t seed = 1;                       // dot patterns (projector k uses seed + k)

  // Checks the rig part (LabRigOptions::Check) and the projectors; throws InvalidArgument
  // naming the field.
  void Check() const;
};

struct RigLayout {
  Rig rig;                            // cameras, plate and trigger (valid: rig.Check() passes)
  std::vector<Projector> projectors;  // above first, then below
};

// Builds the rig and its projectors. Deterministic for given options.
RigLayout MakeRigLayout(const RigLayoutOptions& options = {});

// The default lab layout (MakeRigLayout with default options).
RigLayout MakeLabRigLayout();

}  // namespace footscan
