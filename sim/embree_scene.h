// The scene's geometry in an Embree 3 BVH: one triangle geometry per mesh (plus the plate
// frame), one point-sphere geometry per analytic sphere. Answers closest-hit queries (one ray
// or a 16-ray packet) and occlusion queries (one ray or a 16-ray packet), and the surface attributes at a hit (shading
// normal, albedo, which scene object). Built once per scene (per frameset); immutable and
// thread-safe for queries afterwards. The Scene must outlive the EmbreeScene.
#pragma once

#include <embree3/rtcore.h>

#include <Eigen/Core>

#include <cstdint>
#include <memory>
#include <vector>

#include "calib/refractive_camera.h"
#include "sim/scene.h"

namespace footscan {

// What a ray hit. geometry == kNoGeometry for a miss.
struct RayHit {
  static constexpr uint32_t kNoGeometry = RTC_INVALID_GEOMETRY_ID;
  uint32_t geometry = kNoGeometry;   // index into EmbreeScene's objects
  uint32_t primitive = 0;            // triangle index within the mesh (0 for spheres)
  float u = 0.0f, v = 0.0f;          // barycentrics of vertices 1 and 2 (triangles)
  double distance = 0.0;             // along the (unit) ray direction, metres
  Eigen::Vector3f geometric_normal = Eigen::Vector3f::Zero();  // unnormalised
  bool hit() const { return geometry != kNoGeometry; }
};

// Surface attributes at a hit point.
struct SurfacePoint {
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();  // unit shading normal, facing the ray
  double albedo = 0.0;
  bool foreground = false;
  int mesh_index = -1;    // index into Scene::meshes, or -1
  int sphere_index = -1;  // index into Scene::spheres, or -1
};

// A packet of up to 16 rays in structure-of-arrays form (Embree's RTCRayHit16).
struct alignas(64) RayPacket16 {
  RTCRayHit16 rays;
  int valid[16];
  int size = 0;
  // Clears the packet to `size` inactive rays.
  void Reset();
  void Set(int lane, const Eigen::Vector3d& origin, const Eigen::Vector3d& direction,
           double t_near, double t_far);
  RayHit Hit(int lane) const;
};

// A packet of up to 16 occlusion rays (Embree's RTCRay16), for rtcOccluded16.
struct alignas(64) ShadowPacket16 {
  RTCRay16 rays;
  int valid[16];
  // Clears the packet to inactive rays.
  void Reset();
  void Set(int lane, const Eigen::Vector3d& origin, const Eigen::Vector3d& direction,
           double t_near, double t_far);
  // After EmbreeScene::Occluded: whether the (active) ray of `lane` is blocked.
  bool Occluded(int lane) const { return valid[lane] != 0 && rays.tfar[lane] < 0.0f; }
};

class EmbreeScene {
 public:
  // Adds the plate frame if scene.frame.enabled and `plate` is given. Throws InvalidArgument
  // for a scene that fails Scene::Check, Error if Embree fails.
  EmbreeScene(const Scene& scene, const GlassPlate* plate);
  ~EmbreeScene();
  EmbreeScene(const EmbreeScene&) = delete;
  EmbreeScene& operator=(const EmbreeScene&) = delete;

  // Closest hit along origin + t direction, t in [t_near, t_far]; direction must be unit.
  // `coherent` hints Embree that neighbouring calls trace neighbouring rays.
  RayHit Intersect(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction,
                   double t_near, double t_far, bool coherent = false) const;
  // Closest hits of a packet (rtcIntersect16), in place.
  void Intersect(RayPacket16* packet, bool coherent = true) const;
  // Whether anything lies on the segment origin + t direction, t in [t_near, t_far].
  bool Occluded(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction, double t_near,
                double t_far) const;
  // Occlusion of a packet's active rays (rtcOccluded16), in place.
  void Occluded(ShadowPacket16* packet, bool coherent = true) const;

  // Surface attributes at `hit`; `point` is the hit point, `ray_direction` the ray's.
  SurfacePoint Surface(const RayHit& hit, const Eigen::Vector3d& point,
                       const Eigen::Vector3d& ray_direction) const;

  // Which scene object `hit` belongs to (foreground, mesh_index, sphere_index as Surface
  // gives them) without shading: for the ground truth's mask.
  SurfacePoint Identify(const RayHit& hit) const;

  size_t num_triangles() const { return num_triangles_; }

 private:
  struct Object;
  void AddMesh(const SceneMesh& mesh, int mesh_index);
  void AddSphere(const SceneSphere& sphere, int sphere_index);

  const Scene& scene_;
  RTCDevice device_ = nullptr;
  RTCScene rtc_scene_ = nullptr;
  std::vector<std::unique_ptr<Object>> objects_;  // by Embree geometry id
  std::unique_ptr<SceneMesh> frame_mesh_;
  size_t num_triangles_ = 0;
};

}  // namespace footscan
