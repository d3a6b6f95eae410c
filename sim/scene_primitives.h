// Meshes of simple shapes for scenes and tests: subdivided ellipsoids (a foot-sized stand-in
// while the foot model is not wired in, spheres), rectangles (planes, boards, markers) and the
// frame that holds the glass plate.
#pragma once

#include <Eigen/Core>

#include "calib/refractive_camera.h"
#include "sim/scene.h"

namespace footscan {

// An icosphere with `subdivisions` loop-free midpoint subdivisions (20 * 4^s triangles,
// 10 * 4^s + 2 vertices), scaled to an axis-aligned ellipsoid with `radii` at `center`.
SceneMesh MakeEllipsoidMesh(const Eigen::Vector3d& center, const Eigen::Vector3d& radii,
                            int subdivisions);

// A rectangle centred at `center` spanning center +- half_u +- half_v, split into
// `cells` x `cells` quads of two triangles. Its front face (counter-clockwise) points along
// half_u x half_v.
SceneMesh MakeRectangleMesh(const Eigen::Vector3d& center, const Eigen::Vector3d& half_u,
                            const Eigen::Vector3d& half_v, int cells = 1);

// An axis-aligned box.
SceneMesh MakeBoxMesh(const Eigen::Vector3d& min, const Eigen::Vector3d& max);

// The plate frame: four bars around the plate's size_x_m x size_y_m outline (world x, y),
// their tops at the glass top. Not foreground.
SceneMesh MakePlateFrameMesh(const GlassPlate& plate, const PlateFrameOptions& options);

}  // namespace footscan
