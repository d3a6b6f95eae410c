// A foot-sized demonstration scene for the renderer's benchmark, its contact sheet and smoke
// tests, until the subject generators (foot model, motions, contact) feed real feet: a foot
// stand-in (a subdivided ellipsoid whose underside is flattened onto the glass, as a loaded
// sole is, plus an ankle), skin albedo with smooth seeded variation, and speckle projectors
// beside the rig's stereo pods above and below the glass.
#pragma once

#include <cstdint>

#include "calib/rig.h"
#include "sim/scene.h"

namespace footscan {

struct RenderDemoOptions {
  int subdivisions = 5;         // ellipsoid subdivisions (5: 10242 vertices), [0, 7]
  double foot_length_m = 0.26;  // heel to toe, metres, > 0
  uint64_t seed = 7;            // albedo variation and speckle patterns
  int pattern_width = 1280;     // projector pattern pixels, > 0
  int pattern_height = 1024;    // projector pattern pixels, > 0
  double projector_irradiance = 0.9;  // see Projector::irradiance, >= 0
};

// One projector per stereo pod of `rig` (pods named in RigCamera::pod), at the pod's centre,
// aimed like its cameras.
Scene MakeRenderDemoScene(const Rig& rig, const RenderDemoOptions& options = {});

}  // namespace footscan
