// A heat map of the simulator's ground-contact deformation (sim/contact_deformation.h): the
// displacement magnitude |deformed - rigid| of every fine vertex, seen from below the glass
// (orthographic, world x to the right, world y downwards in the picture: the sole as a camera
// under the plate sees it), interpolated over the triangles facing down, with the contact
// outline (where the sole lies on the glass) drawn in white and a colour bar in millimetres.
// For docs and visual checks of the soft-tissue model.
#pragma once

#include "core/image.h"
#include "core/mesh.h"

#include <string>
#include <vector>

namespace footscan {

struct DeformationHeatmapOptions {
  double pixels_per_mm = 2.0;  // picture scale, px per mm, (0, 20]
  double max_mm = 0.0;         // displacement at the top of the colour scale, mm (0: the largest)
  int margin_px = 20;          // border around the sole, px, >= 0
  bool colour_bar = true;      // add the colour bar and its labels on the right
  void Check() const;          // throws InvalidArgument naming the field
};

struct DeformationHeatmap {
  Image image;                  // 8-bit BGR
  double max_displacement_mm = 0.0;  // over the vertices drawn (facing down)
  double scale_max_mm = 0.0;    // top of the colour scale
};

// `rigid` and `deformed`: the fine mesh before and after pressing (same faces), world frame;
// `contact`: one label per vertex (1 = on the glass). Throws InvalidArgument for mismatched
// sizes or an empty mesh.
DeformationHeatmap MakeDeformationHeatmap(const VertexMatrix& rigid, const VertexMatrix& deformed,
                                          const FaceMatrix& faces,
                                          const std::vector<uint8_t>& contact,
                                          const DeformationHeatmapOptions& options = {});

// One panel of a row of heat maps (e.g. the deformation network's predicted deformation over a
// rocking sequence, the paper's Fig. 7b): the surface without and with the deformation.
struct HeatmapPanel {
  VertexMatrix rigid, deformed;   // same faces
  std::vector<uint8_t> contact;   // per vertex, 1 = on the glass
  std::string caption;            // drawn above the panel
};

// The panels side by side on one colour scale (options.max_mm; 0: the largest displacement of
// all panels), each sole turned so the toes point up, a caption over each and one colour bar.
// Throws InvalidArgument for no panels or mismatched sizes.
Image MakeDeformationHeatmapRow(const std::vector<HeatmapPanel>& panels, const FaceMatrix& faces,
                                const DeformationHeatmapOptions& options = {},
                                double* scale_max_mm = nullptr);

}  // namespace footscan
