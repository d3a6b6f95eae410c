// Following one ray through the scene and the glass plate, and shading what it hits. The plate
// is not in the BVH: it is an analytic slab (calib/refractive_camera.h, GlassPlate) over its
// size_x_m x size_y_m outline, and a ray that meets it is refracted through both surfaces with
// the calibration model's RefractThroughPlate (for rays going down, through the same plate
// seen from the other side). Fresnel reflection at the glass is not modelled; the plate
// attenuates by Scene::glass_transmittance per pass.
#pragma once

#include <Eigen/Core>

#include <array>
#include <cmath>
#include <limits>
#include <vector>

#include "calib/refractive_camera.h"
#include "sim/embree_scene.h"
#include "sim/scene.h"

namespace footscan {

// Where a ray (and its refracted continuations) ended.
struct PathHit {
  RayHit hit;                                            // hit.hit() false: the ray escaped
  Eigen::Vector3d point = Eigen::Vector3d::Zero();       // world hit point
  Eigen::Vector3d direction = Eigen::Vector3d::Zero();   // unit, of the last segment
  Eigen::Vector3d segment_origin = Eigen::Vector3d::Zero();  // start of the last segment
  double depth_m = 0.0;        // from segment_origin to point along direction
  double transmittance = 1.0;  // product of the glass passes
  int glass_passes = 0;
};

class SceneTracer {
 public:
  // `plate` may be null (no glass). Both must outlive the tracer.
  SceneTracer(const Scene& scene, const EmbreeScene& embree, const GlassPlate* plate);

  // Traces from `origin` along unit `direction`; `coherent` hints primary rays.
  PathHit Trace(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction,
                bool coherent = false) const;
  // Radiance towards the viewer at a path's end (background radiance for a miss), including
  // the glass transmittance along the path. Counts its occlusion rays in *shadow_rays.
  double Radiance(const PathHit& path, size_t* shadow_rays) const;
  // Radiance of `count` <= kMaxBatch paths (radiance[i] = Radiance(paths[i])), tracing their
  // occlusion rays towards each light in one coherent 16-ray packet (rtcOccluded16).
  void RadianceBatch(const PathHit* paths, int count, double* radiance,
                     size_t* shadow_rays) const;
  static constexpr int kMaxBatch = 16;

  // Continues a path after its first segment was intersected elsewhere (packet tracing):
  // `first` is the hit of the segment [0, GlassEntry + kGlassContactSlack].
  PathHit Continue(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction,
                   const RayHit& first, bool coherent) const;
  // Distance to where the ray enters the plate, or infinity if it does not.
  double GlassEntry(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction) const;

  // GlassEntry's part that depends only on the origin, for the many rays from one camera
  // centre: which surface the rays can enter through and the plane's offset from the origin.
  struct GlassOrigin {
    Eigen::Vector3d origin = Eigen::Vector3d::Zero();
    int side = 0;            // +1: above the top surface, -1: below the bottom one, 0: neither
    double numerator = 0.0;  // (surface offset - normal . origin), as GlassEntry computes it
  };
  GlassOrigin PrepareGlassOrigin(const Eigen::Vector3d& origin) const;
  // GlassEntry(from.origin, direction), with the same operations (bit for bit).
  double GlassEntry(const GlassOrigin& from, const Eigen::Vector3d& direction) const {
    if (from.side == 0) return std::numeric_limits<double>::infinity();
    const double c = plate_->normal.dot(direction);
    if (from.side > 0 ? !(c < 0.0) : !(c > 0.0)) return std::numeric_limits<double>::infinity();
    const double t = from.numerator / c;
    return InsideOutline(from.origin + t * direction) ? t : std::numeric_limits<double>::infinity();
  }

  // Whether a ray going up from below the plate, entering the glass bottom at distance
  // t_glass, certainly hits nothing before it: no scene geometry lies at or below the glass
  // bottom, and the ray passes the frame's bars (it enters the glass farther inside the outline
  // than it travels sideways between the bars' bottom and the glass). The mirror of
  // EscapesBelow; such first segments need no BVH query (Embree would report a miss).
  bool ClearBelowGlass(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction,
                       double t_glass) const;
  // Refracts a ray (unit `direction`) that enters the plate through both surfaces: where it
  // leaves and its direction there (the slab is parallel: the same as in air); false if it
  // leaves through the plate's edge (into the frame). RefractThroughPlate's result within
  // 1e-12 m (render_tolerance_test.cc).
  bool PassGlass(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction,
                 Eigen::Vector3d* exit, Eigen::Vector3d* direction_out) const;

  // Whether a ray going down into the plate at distance t_glass can only escape to the dark
  // below: no scene geometry lies below the glass bottom, and the ray cannot reach the frame's
  // bars (it enters the glass farther from the outline than it can travel sideways before
  // passing the bars' bottom). Such rays need no refraction (their radiance is the background
  // seen through the glass).
  bool EscapesBelow(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction,
                    double t_glass) const;

  // Continuation rays start this far back inside the glass, so a surface lying on the glass
  // top (a board, the sole in contact) is hit at t = kRestartOffset instead of being skipped.
  static constexpr double kRestartOffset = 1e-6;
  // Objects touching the glass top are hit before the ray enters the plate.
  static constexpr double kGlassContactSlack = 1e-6;

  const Scene& scene() const { return scene_; }

 private:
  bool InsideOutline(const Eigen::Vector3d& point) const {
    return std::abs(point.x()) <= 0.5 * plate_->size_x_m &&
           std::abs(point.y()) <= 0.5 * plate_->size_y_m;
  }

  const Scene& scene_;
  const EmbreeScene& embree_;
  const GlassPlate* plate_;
  std::vector<ProjectorLighting> lights_;
  bool geometry_below_glass_ = false;  // a mesh vertex or sphere below the glass bottom
  bool geometry_near_bottom_ = false;  // ... or within kNearBottom above it
  double reach_below_m_ = 0.0;         // depth below the glass bottom that rays can hit
  std::array<double, kPlateNumParams> plate_up_{};    // the plate as given (normal up)
  std::array<double, kPlateNumParams> plate_down_{};  // the same slab seen from above
  // RefractThroughPlate's per-call constants of plate_up_ / plate_down_ (its unit normal and
  // bottom offset, computed as it computes them), so PassGlass does not redo them per ray.
  struct SlabConstants {
    double normal[3] = {0.0, 0.0, 1.0};
    double bottom = 0.0;
    double thickness = 0.0;
  };
  SlabConstants slab_up_, slab_down_;
  double eta_into_glass_ = 1.0;  // 1 / refractive index
};

}  // namespace footscan
