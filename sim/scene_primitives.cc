#include "sim/scene_primitives.h"

#include <array>
#include <cmath>
#include <map>
#include <utility>
#include <vector>

#include "core/options.h"

namespace footscan {

namespace {

using Triangle = std::array<int, 3>;

// Midpoint subdivision of a unit icosahedron, every new vertex pushed to the unit sphere.
void MakeIcosphere(int subdivisions, std::vector<Eigen::Vector3d>* vertices,
                   std::vector<Triangle>* triangles) {
  const double t = (1.0 + std::sqrt(5.0)) / 2.0;
  *vertices = {{-1, t, 0}, {1, t, 0}, {-1, -t, 0}, {1, -t, 0}, {0, -1, t}, {0, 1, t},
               {0, -1, -t}, {0, 1, -t}, {t, 0, -1}, {t, 0, 1}, {-t, 0, -1}, {-t, 0, 1}};
  for (Eigen::Vector3d& v : *vertices) v.normalize();
  *triangles = {{0, 11, 5}, {0, 5, 1},  {0, 1, 7},   {0, 7, 10}, {0, 10, 11},
                {1, 5, 9},  {5, 11, 4}, {11, 10, 2}, {10, 7, 6}, {7, 1, 8},
                {3, 9, 4},  {3, 4, 2},  {3, 2, 6},   {3, 6, 8},  {3, 8, 9},
                {4, 9, 5},  {2, 4, 11}, {6, 2, 10},  {8, 6, 7},  {9, 8, 1}};
  for (int level = 0; level < subdivisions; ++level) {
    std::map<std::pair<int, int>, int> midpoints;
    auto midpoint = [&](int a, int b) {
      const auto key = std::minmax(a, b);
      auto [it, inserted] = midpoints.try_emplace(key, static_cast<int>(vertices->size()));
      if (inserted) vertices->push_back(((*vertices)[a] + (*vertices)[b]).normalized());
      return it->second;
    };
    std::vector<Triangle> next;
    next.reserve(triangles->size() * 4);
    for (const Triangle& tri : *triangles) {
      const int ab = midpoint(tri[0], tri[1]), bc = midpoint(tri[1], tri[2]),
                ca = midpoint(tri[2], tri[0]);
      next.push_back({tri[0], ab, ca});
      next.push_back({tri[1], bc, ab});
      next.push_back({tri[2], ca, bc});
      next.push_back({ab, bc, ca});
    }
    *triangles = std::move(next);
  }
}

SceneMesh FromLists(const std::vector<Eigen::Vector3d>& vertices,
                    const std::vector<Triangle>& triangles) {
  SceneMesh mesh;
  mesh.vertices.resize(static_cast<Eigen::Index>(vertices.size()), 3);
  for (size_t i = 0; i < vertices.size(); ++i) {
    mesh.vertices.row(static_cast<Eigen::Index>(i)) = vertices[i].transpose();
  }
  mesh.faces.resize(static_cast<Eigen::Index>(triangles.size()), 3);
  for (size_t i = 0; i < triangles.size(); ++i) {
    for (int c = 0; c < 3; ++c) mesh.faces(static_cast<Eigen::Index>(i), c) = triangles[i][c];
  }
  return mesh;
}

}  // namespace

SceneMesh MakeEllipsoidMesh(const Eigen::Vector3d& center, const Eigen::Vector3d& radii,
                            int subdivisions) {
  OptionChecker check("MakeEllipsoidMesh");
  check.InRange("subdivisions", subdivisions, 0, 8);
  check.Greater("min(radii)", radii.minCoeff(), 0.0);
  std::vector<Eigen::Vector3d> vertices;
  std::vector<Triangle> triangles;
  MakeIcosphere(subdivisions, &vertices, &triangles);
  for (Eigen::Vector3d& v : vertices) v = center + radii.cwiseProduct(v);
  SceneMesh mesh = FromLists(vertices, triangles);
  mesh.name = "ellipsoid";
  return mesh;
}

SceneMesh MakeRectangleMesh(const Eigen::Vector3d& center, const Eigen::Vector3d& half_u,
                            const Eigen::Vector3d& half_v, int cells) {
  OptionChecker check("MakeRectangleMesh");
  check.InRange("cells", cells, 1, 4096);
  std::vector<Eigen::Vector3d> vertices;
  std::vector<Triangle> triangles;
  for (int j = 0; j <= cells; ++j) {
    for (int i = 0; i <= cells; ++i) {
      const double u = -1.0 + 2.0 * i / cells, v = -1.0 + 2.0 * j / cells;
      vertices.push_back(center + u * half_u + v * half_v);
    }
  }
  for (int j = 0; j < cells; ++j) {
    for (int i = 0; i < cells; ++i) {
      const int a = j * (cells + 1) + i, b = a + 1, c = a + cells + 1, d = c + 1;
      triangles.push_back({a, b, d});
      triangles.push_back({a, d, c});
    }
  }
  SceneMesh mesh = FromLists(vertices, triangles);
  mesh.name = "rectangle";
  mesh.smooth_shading = false;
  return mesh;
}

SceneMesh MakeBoxMesh(const Eigen::Vector3d& min, const Eigen::Vector3d& max) {
  std::vector<Eigen::Vector3d> vertices;
  for (int k = 0; k < 8; ++k) {
    vertices.emplace_back(k & 1 ? max.x() : min.x(), k & 2 ? max.y() : min.y(),
                          k & 4 ? max.z() : min.z());
  }
  // Outward counter-clockwise faces: -z, +z, -y, +y, -x, +x.
  const std::vector<Triangle> triangles = {{0, 2, 3}, {0, 3, 1}, {4, 5, 7}, {4, 7, 6},
                                           {0, 1, 5}, {0, 5, 4}, {2, 6, 7}, {2, 7, 3},
                                           {0, 4, 6}, {0, 6, 2}, {1, 3, 7}, {1, 7, 5}};
  SceneMesh mesh = FromLists(vertices, triangles);
  mesh.name = "box";
  mesh.smooth_shading = false;
  return mesh;
}

SceneMesh MakePlateFrameMesh(const GlassPlate& plate, const PlateFrameOptions& options) {
  const double hx = 0.5 * plate.size_x_m, hy = 0.5 * plate.size_y_m;
  const double w = options.bar_width_m, top = plate.offset_m,
               bottom = plate.offset_m - options.bar_depth_m;
  const std::array<std::pair<Eigen::Vector3d, Eigen::Vector3d>, 4> bars = {{
      {{-hx - w, -hy - w, bottom}, {hx + w, -hy, top}},
      {{-hx - w, hy, bottom}, {hx + w, hy + w, top}},
      {{-hx - w, -hy, bottom}, {-hx, hy, top}},
      {{hx, -hy, bottom}, {hx + w, hy, top}},
  }};
  SceneMesh frame;
  frame.name = "plate_frame";
  frame.vertices.resize(0, 3);
  frame.faces.resize(0, 3);
  for (const auto& [min, max] : bars) {
    const SceneMesh box = MakeBoxMesh(min, max);
    const Eigen::Index base = frame.vertices.rows();
    frame.vertices.conservativeResize(base + box.vertices.rows(), 3);
    frame.vertices.bottomRows(box.vertices.rows()) = box.vertices;
    const Eigen::Index face_base = frame.faces.rows();
    frame.faces.conservativeResize(face_base + box.faces.rows(), 3);
    frame.faces.bottomRows(box.faces.rows()) = box.faces.array() + static_cast<int>(base);
  }
  frame.albedo = options.albedo;
  frame.foreground = false;
  frame.smooth_shading = false;
  return frame;
}

}  // namespace footscan
