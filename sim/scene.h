// What the simulator renders: triangle meshes (the foot, boards, test targets) and analytic
// spheres with Lambertian albedo, the frame that holds the glass plate, ambient light, the
// speckle projectors, and the dark background. The glass plate itself is not part of the scene:
// it is described once, in the rig (calib/rig.h), and the renderer takes it from there.
//
// Albedo is per vertex (interpolated with the barycentrics of the hit), or a texture function
// of the world point (checkerboards, markers), or one uniform value. Everything is in metres in
// the world frame (origin at the centre of the glass top, +z up).
#pragma once

#include <Eigen/Core>

#include <functional>
#include <string>
#include <vector>

#include "core/mesh.h"
#include "sim/projector.h"

namespace footscan {

// Albedo in [0, 1] at a world point (a texture); must be thread-safe (called in parallel).
using AlbedoFunction = std::function<double(const Eigen::Vector3d& point_in_world)>;

struct SceneMesh {
  std::string name;                   // for logs and ground truth, e.g. "foot"
  VertexMatrix vertices;              // world frame, metres
  FaceMatrix faces;                   // triangles, counter-clockwise seen from outside
  std::vector<float> vertex_albedo;   // one per vertex in [0, 1], or empty
  AlbedoFunction albedo_function;     // if set, overrides vertex_albedo
  double albedo = 0.6;                // used when neither of the above is given, [0, 1]
  bool foreground = true;             // counts in the ground-truth foreground mask
  bool smooth_shading = true;         // interpolate vertex normals (false: flat faces)
};

// An exact sphere (Embree's analytic sphere primitive), for tests of known geometry.
struct SceneSphere {
  std::string name;
  Eigen::Vector3d center = Eigen::Vector3d::Zero();  // world, metres
  double radius_m = 0.05;                            // > 0
  double albedo = 0.8;                               // [0, 1]
  bool foreground = true;
};

// The aluminium frame around the glass plate: four bars along the plate's edges, their top
// flush with the glass top, their inner faces against the glass edges.
struct PlateFrameOptions {
  bool enabled = true;
  double bar_width_m = 0.04;   // width of a bar outside the glass edge, metres, > 0
  double bar_depth_m = 0.04;   // height of a bar, from the glass top down, metres, > 0
  double albedo = 0.25;        // anodised aluminium, [0, 1]
};

struct Scene {
  std::vector<SceneMesh> meshes;
  std::vector<SceneSphere> spheres;
  std::vector<Projector> projectors;
  PlateFrameOptions frame;
  double ambient_irradiance = 0.25;   // uniform ambient light (albedo 1 -> radiance), >= 0
  double background_radiance = 0.02;  // radiance of rays that hit nothing (dark room), >= 0
  double glass_transmittance = 0.92;  // fraction of light passing the plate once, (0, 1]

  // Throws InvalidArgument naming the field, e.g. "Scene::meshes[1].faces: index 12 out of
  // range for 10 vertices".
  void Check() const;
  size_t NumTriangles() const;
};

}  // namespace footscan
