// A small orthographic software rasteriser for report pictures of foot meshes (world frame,
// metres, +z up): the sole as a camera under the glass sees it (world x to the right, world y
// downwards in the picture, as sim/deformation_heatmap.h draws it) and the medial/lateral side
// view (world x to the right, z up). Per-vertex colours are interpolated over the triangles
// (barycentric), shaded by |n . view| so the shape reads, with a z-buffer. No GPU, no window:
// it runs in tests and on headless machines.
#pragma once

#include <opencv2/core.hpp>

#include <vector>

#include <Eigen/Geometry>

#include "core/mesh.h"

namespace footscan {

enum class MeshView {
  kSole,  // from below (looking up +z): x right, y down
  kSide,  // from -y (looking along +y): x right, z up
};

struct MeshRenderOptions {
  double pixels_per_mm = 1.5;  // picture scale, px per mm, (0, 20]
  int margin_px = 12;          // border around the mesh, px, >= 0
  double ambient = 0.35;       // shading floor (0: black where the surface is edge-on), [0, 1]
  // The world box drawn (metres, min and max corner); empty (min > max): the mesh's own
  // bounds. Give one box to several frames so their pictures share scale and position.
  Eigen::AlignedBox3d bounds;
  void Check() const;  // throws InvalidArgument naming the field
};

// Colours (BGR, one cv::Vec3b per vertex). Returns an 8-bit BGR picture with a white
// background. Throws InvalidArgument for an empty mesh or a colour count != vertex count.
cv::Mat RenderMesh(const VertexMatrix& vertices, const FaceMatrix& faces,
                   const std::vector<cv::Vec3b>& colours, MeshView view,
                   const MeshRenderOptions& options = {});

// Colour of a value in [0, 1] on the perceptually ordered "viridis"-like map OpenCV ships
// (cv::COLORMAP_VIRIDIS); values outside are clamped.
cv::Vec3b ColourMapValue(double value);

// A vertical colour bar (height px) from 0 to `max_value`, labelled with `unit` every
// quarter, as a BGR picture to put beside a heat map.
cv::Mat ColourBar(int height_px, double max_value, const char* unit);

}  // namespace footscan
