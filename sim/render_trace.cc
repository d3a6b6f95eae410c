#include "sim/render_trace.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

namespace footscan {

namespace {

constexpr double kInfinity = std::numeric_limits<double>::infinity();
// Occlusion rays skip this much at both ends (BVH coordinates are single precision).
constexpr double kShadowEpsilon = 1e-5;
// Geometry this close above the glass bottom might be hit within a first segment's contact
// slack (and Embree's single precision), so it disables ClearBelowGlass.
constexpr double kNearBottom = 1e-4;

}  // namespace

SceneTracer::SceneTracer(const Scene& scene, const EmbreeScene& embree, const GlassPlate* plate)
    : scene_(scene), embree_(embree), plate_(plate) {
  if (plate_ != nullptr) {
    plate_->Check();
    plate_up_ = plate_->ToArray();
    // The slab seen from above: normal flipped, "top" = the original bottom surface
    // ({-n . x = thickness - offset} = {n . x = offset - thickness}).
    const Eigen::Vector3d normal = plate_->normal.normalized();
    plate_down_ = {-normal.x(), -normal.y(), -normal.z(), plate_->thickness_m - plate_->offset_m,
                   plate_->thickness_m};
    for (auto [params, slab] : {std::pair{&plate_up_, &slab_up_}, {&plate_down_, &slab_down_}}) {
      const double* plate_params = params->data();
      const double inverse_norm = 1.0 / std::sqrt(internal::Dot3(plate_params, plate_params));
      for (int i = 0; i < 3; ++i) slab->normal[i] = plate_params[i] * inverse_norm;
      slab->bottom = plate_params[3] - plate_params[4];
      slab->thickness = plate_params[4];
    }
    eta_into_glass_ = 1.0 / plate_->refractive_index;
  }
  if (plate_ != nullptr) {
    const double bottom = plate_->offset_m - plate_->thickness_m;
    for (const SceneMesh& mesh : scene.meshes) {
      for (Eigen::Index v = 0; v < mesh.vertices.rows(); ++v) {
        const double height = plate_->normal.dot(mesh.vertices.row(v).transpose());
        geometry_below_glass_ = geometry_below_glass_ || height < bottom;
        geometry_near_bottom_ = geometry_near_bottom_ || height < bottom + kNearBottom;
      }
    }
    for (const SceneSphere& sphere : scene.spheres) {
      const double height = plate_->normal.dot(sphere.center) - sphere.radius_m;
      geometry_below_glass_ = geometry_below_glass_ || height < bottom;
      geometry_near_bottom_ = geometry_near_bottom_ || height < bottom + kNearBottom;
    }
    reach_below_m_ = plate_->thickness_m +
                     (scene.frame.enabled
                          ? std::max(0.0, scene.frame.bar_depth_m - plate_->thickness_m)
                          : 0.0);
  }
  lights_.reserve(scene.projectors.size());
  for (const Projector& projector : scene.projectors) {
    lights_.emplace_back(projector, plate_, scene.glass_transmittance);
  }
}

bool SceneTracer::EscapesBelow(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction,
                               double t_glass) const {
  const double c = plate_->normal.dot(direction);
  if (geometry_below_glass_ || !(c < 0.0)) return false;
  // Sideways travel through the glass and down to the bars' bottom is at most
  // reach * tan(angle in air) (refraction only steepens the ray in the glass).
  const double tan_air = std::sqrt(std::max(0.0, 1.0 - c * c)) / -c;
  const double margin = reach_below_m_ * tan_air + 1e-6;
  const Eigen::Vector3d entry = origin + t_glass * direction;
  return std::abs(entry.x()) < 0.5 * plate_->size_x_m - margin &&
         std::abs(entry.y()) < 0.5 * plate_->size_y_m - margin;
}

bool SceneTracer::ClearBelowGlass(const Eigen::Vector3d& origin,
                                  const Eigen::Vector3d& direction, double t_glass) const {
  if (plate_ == nullptr || geometry_near_bottom_ || !std::isfinite(t_glass)) return false;
  const double c = plate_->normal.dot(direction);
  if (!(c > 0.0)) return false;
  // Sideways travel from the bars' bottom up to the glass is at most reach * tan(angle).
  const double tan_air = std::sqrt(std::max(0.0, 1.0 - c * c)) / c;
  const double margin = reach_below_m_ * tan_air + 1e-6;
  const Eigen::Vector3d entry = origin + t_glass * direction;
  return std::abs(entry.x()) < 0.5 * plate_->size_x_m - margin &&
         std::abs(entry.y()) < 0.5 * plate_->size_y_m - margin;
}

SceneTracer::GlassOrigin SceneTracer::PrepareGlassOrigin(const Eigen::Vector3d& origin) const {
  GlassOrigin from;
  from.origin = origin;
  if (plate_ == nullptr) return from;
  const double s = plate_->normal.dot(origin);
  const double top = plate_->offset_m, bottom = plate_->offset_m - plate_->thickness_m;
  if (s > top) {
    from.side = 1;
    from.numerator = top - s;
  } else if (s < bottom) {
    from.side = -1;
    from.numerator = bottom - s;
  }
  return from;
}

bool SceneTracer::PassGlass(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction,
                            Eigen::Vector3d* exit, Eigen::Vector3d* direction_out) const {
  // calib's RefractThroughPlate for a unit direction, with Snell's law written out once: the
  // ray enters the bottom surface at cos_air, crosses the glass at cos_glass, and the top
  // surface, parallel to it, turns it back to its direction in air (refracting with the
  // inverse ratio undoes the first refraction), so direction_out = direction.
  const SlabConstants& slab = plate_->normal.dot(direction) > 0.0 ? slab_up_ : slab_down_;
  const double* o = origin.data();
  const double* d = direction.data();
  const double gap = slab.bottom - internal::Dot3(slab.normal, o);
  if (!(gap > 0.0)) return false;
  const double cos_air = internal::Dot3(slab.normal, d);
  if (!(cos_air > 0.0)) return false;
  const double eta = eta_into_glass_;
  const double sin2_glass = eta * eta * (1.0 - cos_air * cos_air);
  if (!(sin2_glass < 1.0)) return false;
  const double cos_glass = std::sqrt(1.0 - sin2_glass);
  const double along_normal = cos_glass - eta * cos_air;
  // Path lengths gap / cos_air in air and thickness / cos_glass in the glass, one division.
  const double inverse = 1.0 / (cos_air * cos_glass);
  const double s_air = gap * cos_glass * inverse;
  const double s_glass = slab.thickness * cos_air * inverse;
  double* top = exit->data();
  for (int i = 0; i < 3; ++i) {
    const double d_glass = eta * d[i] + along_normal * slab.normal[i];
    top[i] = o[i] + s_air * d[i] + s_glass * d_glass;
  }
  *direction_out = direction;
  return InsideOutline(*exit);
}

double SceneTracer::GlassEntry(const Eigen::Vector3d& origin,
                               const Eigen::Vector3d& direction) const {
  if (plate_ == nullptr) return kInfinity;
  const double s = plate_->normal.dot(origin), c = plate_->normal.dot(direction);
  const double top = plate_->offset_m, bottom = plate_->offset_m - plate_->thickness_m;
  double t = kInfinity;
  if (s > top && c < 0.0) {
    t = (top - s) / c;
  } else if (s < bottom && c > 0.0) {
    t = (bottom - s) / c;
  } else {
    return kInfinity;
  }
  return InsideOutline(origin + t * direction) ? t : kInfinity;
}

PathHit SceneTracer::Trace(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction,
                           bool coherent) const {
  const double t_glass = GlassEntry(origin, direction);
  const RayHit first = embree_.Intersect(origin, direction, 0.0, t_glass + kGlassContactSlack,
                                         coherent);
  return Continue(origin, direction, first, coherent);
}

PathHit SceneTracer::Continue(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction,
                              const RayHit& first, bool coherent) const {
  PathHit path;
  Eigen::Vector3d o = origin, d = direction;
  double restart = 0.0;
  path.segment_origin = origin;
  RayHit hit = first;
  for (int pass = 0;; ++pass) {
    path.direction = d;
    if (hit.hit()) {
      path.hit = hit;
      path.point = o + hit.distance * d;
      path.depth_m = hit.distance - restart;
      return path;
    }
    const double t_glass = GlassEntry(o, d);
    if (!std::isfinite(t_glass) || pass >= 2) return path;  // escaped
    if (EscapesBelow(o, d, t_glass)) {
      path.transmittance *= scene_.glass_transmittance;
      ++path.glass_passes;
      return path;
    }
    Eigen::Vector3d exit, d_out;
    if (!PassGlass(o, d, &exit, &d_out)) return path;  // leaves through the edge: dark
    path.transmittance *= scene_.glass_transmittance;
    ++path.glass_passes;
    path.segment_origin = exit;
    restart = kRestartOffset;
    o = exit - restart * d_out;
    d = d_out;
    hit = embree_.Intersect(o, d, 0.0, GlassEntry(o, d) + kGlassContactSlack, coherent);
  }
}

double SceneTracer::Radiance(const PathHit& path, size_t* shadow_rays) const {
  if (!path.hit.hit()) return scene_.background_radiance * path.transmittance;
  const SurfacePoint surface = embree_.Surface(path.hit, path.point, path.direction);
  double irradiance = scene_.ambient_irradiance;
  for (const ProjectorLighting& lighting : lights_) {
    const auto light = lighting.LightAt(path.point, &surface.normal);
    if (!light) continue;
    const double cosine = surface.normal.dot(light->to_light);
    if (cosine <= 0.0) continue;
    if (light->free_path_m > 2.0 * kShadowEpsilon) {
      ++*shadow_rays;
      if (embree_.Occluded(path.point, light->to_light, kShadowEpsilon,
                           light->free_path_m - kShadowEpsilon)) {
        continue;
      }
    }
    irradiance += cosine * light->irradiance;
  }
  return surface.albedo * irradiance * path.transmittance;
}

void SceneTracer::RadianceBatch(const PathHit* paths, int count, double* radiance,
                                size_t* shadow_rays) const {
  SurfacePoint surfaces[kMaxBatch];
  Eigen::Vector3d points[kMaxBatch], normals[kMaxBatch];
  double irradiance[kMaxBatch] = {}, contribution[kMaxBatch] = {};
  bool hit[kMaxBatch], lit[kMaxBatch];
  ProjectorLight lights[kMaxBatch];
  for (int lane = 0; lane < count; ++lane) {
    const PathHit& path = paths[lane];
    hit[lane] = path.hit.hit();
    if (!hit[lane]) continue;
    surfaces[lane] = embree_.Surface(path.hit, path.point, path.direction);
    irradiance[lane] = scene_.ambient_irradiance;
    points[lane] = path.point;
    normals[lane] = surfaces[lane].normal;
  }
  ShadowPacket16 packet;
  // Per light, in Radiance's order, so each path sums the same terms in the same order.
  for (const ProjectorLighting& lighting : lights_) {
    lighting.LightBatch(points, normals, hit, count, lights, lit);
    packet.Reset();
    bool any_ray = false;
    for (int lane = 0; lane < count; ++lane) {
      if (!lit[lane]) continue;
      const ProjectorLight& light = lights[lane];
      const double cosine = normals[lane].dot(light.to_light);
      if (cosine <= 0.0) {
        lit[lane] = false;
        continue;
      }
      contribution[lane] = cosine * light.irradiance;
      if (light.free_path_m > 2.0 * kShadowEpsilon) {
        ++*shadow_rays;
        any_ray = true;
        packet.Set(lane, points[lane], light.to_light, kShadowEpsilon,
                   light.free_path_m - kShadowEpsilon);
      }
    }
    if (any_ray) embree_.Occluded(&packet, /*coherent=*/true);
    for (int lane = 0; lane < count; ++lane) {
      if (lit[lane] && !packet.Occluded(lane)) irradiance[lane] += contribution[lane];
    }
  }
  for (int lane = 0; lane < count; ++lane) {
    const PathHit& path = paths[lane];
    radiance[lane] = path.hit.hit()
                         ? surfaces[lane].albedo * irradiance[lane] * path.transmittance
                         : scene_.background_radiance * path.transmittance;
  }
}

}  // namespace footscan
