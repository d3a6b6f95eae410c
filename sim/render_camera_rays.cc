#include "sim/render_camera_rays.h"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <list>
#include <mutex>
#include <utility>

#include "core/error.h"
#include "core/options.h"

namespace footscan {

CameraRayTable::CameraRayTable(const PinholeCamera& camera, int spacing_px)
    : spacing_px_(spacing_px), inverse_spacing_(1.0 / spacing_px) {
  OptionChecker check("CameraRayTable");
  check.InRange("spacing_px", spacing_px, 1, 64);
  // Nodes at u = -0.5 + i * spacing, covering the sensor plus one node beyond its far edge.
  nodes_x_ = camera.width() / spacing_px + 2;
  nodes_y_ = camera.height() / spacing_px + 2;
  nodes_.resize(static_cast<size_t>(nodes_x_) * nodes_y_);
  for (int j = 0; j < nodes_y_; ++j) {
    for (int i = 0; i < nodes_x_; ++i) {
      const Eigen::Vector2d pixel(-0.5 + i * spacing_px, -0.5 + j * spacing_px);
      const auto ray = camera.UnprojectToCam(pixel);
      if (!ray) {
        throw NumericalError(fmt::format(
            "CameraRayTable: the distortion of the camera cannot be inverted at pixel ({}, {}); "
            "the most likely cause is distortion coefficients far too large",
            pixel.x(), pixel.y()));
      }
      nodes_[static_cast<size_t>(j) * nodes_x_ + i] = Eigen::Vector2d(ray->x(), ray->y());
    }
  }
}

namespace {

struct RayTableKey {
  std::array<double, kPinholeNumParams> params{};
  int width = 0, height = 0, spacing_px = 0;
  bool operator==(const RayTableKey&) const = default;
};

}  // namespace

std::shared_ptr<const CameraRayTable> SharedCameraRayTable(const PinholeCamera& camera,
                                                           int spacing_px) {
  RayTableKey key;
  std::copy(camera.params(), camera.params() + kPinholeNumParams, key.params.begin());
  key.width = camera.width();
  key.height = camera.height();
  key.spacing_px = spacing_px;
  static std::mutex mutex;
  // Most recently used first.
  static std::list<std::pair<RayTableKey, std::shared_ptr<const CameraRayTable>>> tables;
  {
    const std::lock_guard<std::mutex> lock(mutex);
    for (auto it = tables.begin(); it != tables.end(); ++it) {
      if (it->first == key) {
        tables.splice(tables.begin(), tables, it);
        return tables.front().second;
      }
    }
  }
  // Built outside the lock (two threads may build the same table; both are equal).
  auto table = std::make_shared<const CameraRayTable>(camera, spacing_px);
  const std::lock_guard<std::mutex> lock(mutex);
  tables.emplace_front(key, table);
  if (tables.size() > kMaxSharedRayTables) tables.pop_back();
  return table;
}

}  // namespace footscan
