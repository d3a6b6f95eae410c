// The interface between the depth stage and the fusion stage of reconstruction
// (docs/reconstruction.md): what one stereo pod saw of the frameset, as oriented world points.
//
// Depth is stored as world points rather than as depth along a pinhole ray because the pods
// under the glass see through a refracting slab: a pixel's ray is not a straight line from the
// camera centre. Each sample therefore carries the last, straight segment of its viewing ray
// (in air, above the glass): `point = ray_origin + t * ray_direction` for some t > 0. For a
// camera in air the origin is the camera centre; for a camera under the plate it is where the
// ray leaves the glass top (the origin RefractiveCamera::Unproject returns). Fusion, the
// multi-view consistency test and the COLMAP export all work from these samples and the rig,
// never from a pod's rectification.
#pragma once

#include <Eigen/Core>

#include <string>
#include <vector>

#include "core/types.h"

namespace footscan {

struct DepthSample {
  Eigen::Vector3f point_in_world = Eigen::Vector3f::Zero();  // metres, world frame
  Eigen::Vector3f ray_origin_in_world = Eigen::Vector3f::Zero();  // start of the last segment
  Eigen::Vector3f ray_direction = Eigen::Vector3f::Zero();  // unit, from the origin to the point
  Eigen::Vector3f normal_in_world = Eigen::Vector3f::Zero();  // unit, facing the camera
                                                              // (normal . ray_direction < 0);
                                                              // zero when unknown
  Eigen::Vector2f pixel = Eigen::Vector2f::Zero();  // in the reference camera, OpenCV convention
  float confidence = 1.0f;                          // [0, 1], 1 = best
};

// One pod's depth: the samples of its reference camera (the pod's first camera in rig order).
struct DepthMap {
  camera_id_t camera_id = 0;  // reference camera
  std::string pod;            // the rig's pod name (RigCamera::pod)
  int width = 0;              // reference camera image size, px
  int height = 0;
  std::vector<DepthSample> samples;
};

}  // namespace footscan
