#include "sim/scene.h"

#include <fmt/format.h>

#include <cmath>

#include "core/error.h"
#include "core/options.h"

namespace footscan {

namespace {

void CheckMesh(const SceneMesh& mesh, size_t index) {
  const std::string prefix = fmt::format("Scene::meshes[{}] ('{}')", index, mesh.name);
  const Eigen::Index num_vertices = mesh.vertices.rows();
  if (mesh.faces.rows() == 0) throw InvalidArgument(prefix + ".faces: must not be empty");
  for (Eigen::Index f = 0; f < mesh.faces.rows(); ++f) {
    for (int c = 0; c < 3; ++c) {
      const int v = mesh.faces(f, c);
      if (v < 0 || v >= num_vertices) {
        throw InvalidArgument(fmt::format("{}.faces[{}]: index {} out of range for {} vertices",
                                          prefix, f, v, num_vertices));
      }
    }
  }
  if (!mesh.vertices.allFinite()) throw InvalidArgument(prefix + ".vertices: must be finite");
  if (!mesh.vertex_albedo.empty() &&
      mesh.vertex_albedo.size() != static_cast<size_t>(num_vertices)) {
    throw InvalidArgument(fmt::format("{}.vertex_albedo: has {} values, expected one per vertex "
                                      "({}) or none",
                                      prefix, mesh.vertex_albedo.size(), num_vertices));
  }
  OptionChecker check(prefix);
  check.InRange("albedo", mesh.albedo, 0.0, 1.0);
}

}  // namespace

void Scene::Check() const {
  for (size_t i = 0; i < meshes.size(); ++i) CheckMesh(meshes[i], i);
  for (size_t i = 0; i < spheres.size(); ++i) {
    OptionChecker check(fmt::format("Scene::spheres[{}]", i));
    check.Greater("radius_m", spheres[i].radius_m, 0.0);
    check.InRange("albedo", spheres[i].albedo, 0.0, 1.0);
    check.That("center", fmt::format("({}, {}, {})", spheres[i].center.x(), spheres[i].center.y(), spheres[i].center.z()), spheres[i].center.allFinite(),
               "must be finite");
  }
  for (const Projector& projector : projectors) projector.Check();
  OptionChecker check("Scene");
  check.GreaterEqual("ambient_irradiance", ambient_irradiance, 0.0);
  check.GreaterEqual("background_radiance", background_radiance, 0.0);
  check.InRange("glass_transmittance", glass_transmittance, 1e-6, 1.0);
  check.Greater("frame.bar_width_m", frame.bar_width_m, 0.0);
  check.Greater("frame.bar_depth_m", frame.bar_depth_m, 0.0);
  check.InRange("frame.albedo", frame.albedo, 0.0, 1.0);
}

size_t Scene::NumTriangles() const {
  size_t count = 0;
  for (const SceneMesh& mesh : meshes) count += static_cast<size_t>(mesh.faces.rows());
  return count;
}

}  // namespace footscan
