// The simulator's renderer: renders a Scene through every camera of a Rig into 8-bit mono
// images with ground truth, as the real rig would have recorded them.
//
// Per pixel, samples_per_axis^2 stratified, jittered samples (seeded) are traced through the
// camera's exact model: Brown-Conrady distortion (calib/pinhole_camera.h, via a verified
// interpolation table, render_camera_rays.h) and, for cameras below the glass, refraction at
// both plate surfaces (calib/refractive_camera.h). Surfaces are Lambertian, lit by ambient
// light and by speckle projectors with shadows; their mean radiance times the sensor gain is
// the pixel's signal, which the sensor model turns into DN (sensor.h). Ground truth comes from
// one extra ray through each pixel centre. Cameras and their rows are rendered in parallel
// (core/parallel.h, nested loops); the primary rays go through Embree in 16-ray packets, and
// each packet's shadow rays towards a projector in one more (docs/simulation-render-perf.md).
//
//   const Rig rig = MakeExampleLabRig();
//   Scene scene = ...;  // meshes, projectors
//   FramesetRender frameset = RenderFrameset(scene, rig, RenderOptions{});
//   WriteImage("cam1.png", frameset.cameras[0].image);
#pragma once

#include <opencv2/core/mat.hpp>

#include <cstdint>
#include <string>
#include <vector>

#include "calib/rig.h"
#include "core/image.h"
#include "core/types.h"
#include "sim/scene.h"
#include "sim/sensor.h"

namespace footscan {

struct RenderOptions {
  int samples_per_axis = 2;      // n: n x n stratified samples per pixel, [1, 64]
  SensorOptions sensor;          // gain, noise, defocus
  uint64_t seed = 1;             // jitter and noise; with frame_index, fixes every random choice
  uint64_t frame_index = 0;      // mixed into the seed, so successive frames get fresh noise
  bool ground_truth = true;      // depth and foreground mask from the pixel-centre ray
  bool hit_ids = false;          // also mesh index, triangle, barycentrics, world point
  bool keep_signal = false;      // also keep the noise-free signal (DN, float) per camera
  int ray_table_spacing_px = 4;  // undistortion table spacing (render_camera_rays.h), [1, 64]
  void Check() const;
};

// One camera's rendering. Ground-truth images are at the pixel centres; depth_m is the distance
// along the pixel-centre ray's last segment: from the camera centre for a camera in air, from
// the point where the ray leaves the glass top for a camera below the plate (the origin that
// RefractiveCamera::Unproject returns), so point = origin + depth_m * direction. NaN where the
// ray hit nothing.
struct CameraRender {
  camera_id_t camera_id = 0;
  std::string camera_name;
  Image image;                // 8-bit mono, the camera's frame
  cv::Mat1f signal_dn;        // noise-free mean signal before the sensor (keep_signal)
  cv::Mat1f depth_m;          // ground_truth: metres, NaN = no hit
  Image mask;                 // ground_truth: 255 where a foreground object is hit, else 0
  cv::Mat1i mesh_index;       // hit_ids: index into Scene::meshes, -1 otherwise
  cv::Mat1i triangle;         // hit_ids: triangle within that mesh, -1 otherwise
  cv::Mat2f barycentric;      // hit_ids: (u, v) weights of the triangle's vertices 1 and 2
  cv::Mat3f point_in_world;   // hit_ids: hit point, NaN = no hit
};

struct RenderSummary {
  size_t num_cameras = 0;
  size_t num_triangles = 0;
  size_t primary_rays = 0;      // samples plus ground-truth rays (first segments)
  size_t shadow_rays = 0;
  double build_seconds = 0.0;   // BVH build
  double render_seconds = 0.0;  // tracing, shading, sensor
  // "12 cameras, 63.0 M primary rays, 12.1 M shadow rays in 3.21 s (BVH 0.01 s)".
  std::string BriefReport() const;
};

struct FramesetRender {
  std::vector<CameraRender> cameras;  // in the rig's camera order
  RenderSummary summary;
};

// Renders every camera of `rig`. The glass plate is the rig's (required if a camera or a
// projector is below the glass). Throws InvalidArgument for bad options, scene or rig.
FramesetRender RenderFrameset(const Scene& scene, const Rig& rig, const RenderOptions& options);

// Renders the cameras with the given ids only (NotFound for an unknown id).
FramesetRender RenderCameras(const Scene& scene, const Rig& rig,
                             const std::vector<camera_id_t>& camera_ids,
                             const RenderOptions& options);

}  // namespace footscan
