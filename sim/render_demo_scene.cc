#include "sim/render_demo_scene.h"

#include <cmath>
#include <map>
#include <random>
#include <string>
#include <vector>

#include "core/options.h"
#include "sim/scene_primitives.h"

namespace footscan {

namespace {

// Smooth albedo variation: a few random plane waves over a base skin tone.
std::vector<float> SkinAlbedo(const VertexMatrix& vertices, uint64_t seed) {
  std::mt19937_64 random(seed);
  std::normal_distribution<double> normal(0.0, 1.0);
  std::uniform_real_distribution<double> phase(0.0, 6.283185307179586);
  struct Wave {
    Eigen::Vector3d k;
    double phase;
  };
  std::vector<Wave> waves;
  for (int i = 0; i < 8; ++i) {
    const Eigen::Vector3d direction(normal(random), normal(random), normal(random));
    waves.push_back({direction.normalized() * (40.0 + 25.0 * i), phase(random)});
  }
  std::vector<float> albedo(static_cast<size_t>(vertices.rows()));
  for (Eigen::Index v = 0; v < vertices.rows(); ++v) {
    const Eigen::Vector3d p = vertices.row(v).transpose();
    double value = 0.0;
    for (const Wave& wave : waves) value += std::sin(wave.k.dot(p) + wave.phase);
    albedo[static_cast<size_t>(v)] = static_cast<float>(0.58 + 0.035 * value);
  }
  return albedo;
}

}  // namespace

Scene MakeRenderDemoScene(const Rig& rig, const RenderDemoOptions& options) {
  OptionChecker check("RenderDemoOptions");
  check.InRange("subdivisions", options.subdivisions, 0, 7);
  check.Greater("foot_length_m", options.foot_length_m, 0.0);
  check.GreaterEqual("projector_irradiance", options.projector_irradiance, 0.0);

  Scene scene;
  const double length = options.foot_length_m;
  // The sole: an ellipsoid sunk 8 mm into the glass and flattened onto its top.
  SceneMesh foot = MakeEllipsoidMesh(Eigen::Vector3d(0.0, 0.0, 0.032),
                                     Eigen::Vector3d(0.5 * length, 0.17 * length, 0.04),
                                     options.subdivisions);
  for (Eigen::Index v = 0; v < foot.vertices.rows(); ++v) {
    foot.vertices(v, 2) = std::max(foot.vertices(v, 2), 0.0);
  }
  foot.name = "foot";
  foot.vertex_albedo = SkinAlbedo(foot.vertices, options.seed);
  scene.meshes.push_back(foot);
  SceneMesh ankle = MakeEllipsoidMesh(Eigen::Vector3d(-0.3 * length, 0.0, 0.1),
                                      Eigen::Vector3d(0.045, 0.04, 0.07),
                                      std::max(0, options.subdivisions - 1));
  ankle.name = "ankle";
  ankle.vertex_albedo = SkinAlbedo(ankle.vertices, options.seed + 1);
  scene.meshes.push_back(ankle);

  // Projectors at the pods' centres, looking where the pod's cameras look.
  std::map<std::string, std::vector<const RigCamera*>> pods;
  for (const RigCamera& camera : rig.cameras) {
    if (!camera.pod.empty()) pods[camera.pod].push_back(&camera);
  }
  uint64_t pattern_seed = options.seed * 1000;
  for (const auto& [name, cameras] : pods) {
    Eigen::Vector3d center = Eigen::Vector3d::Zero(), forward = Eigen::Vector3d::Zero();
    for (const RigCamera* camera : cameras) {
      center += camera->center_in_world();
      forward += camera->cam_from_world.rotation.inverse() * Eigen::Vector3d::UnitZ();
    }
    center /= static_cast<double>(cameras.size());
    forward.normalize();
    const CameraRole role = cameras.front()->role;
    // Aim at the point of the view axis nearest the glass top's centre line.
    const double reach = role == CameraRole::kBelow ? -center.z() / forward.z()
                                                    : (0.05 - center.z()) / forward.z();
    const Eigen::Vector3d target = center + reach * forward;
    SpecklePatternOptions pattern;
    pattern.width = options.pattern_width;
    pattern.height = options.pattern_height;
    pattern.seed = ++pattern_seed;
    const Eigen::Vector3d up = role == CameraRole::kBelow ? Eigen::Vector3d::UnitY()
                                                          : Eigen::Vector3d::UnitZ();
    scene.projectors.push_back(MakeSpeckleProjector("projector-" + name, role, center, target,
                                                    up, 0.75, pattern,
                                                    options.projector_irradiance));
  }
  return scene;
}

}  // namespace footscan
