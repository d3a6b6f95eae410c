#include "sim/embree_scene.h"

#include <fmt/format.h>

#include <cmath>
#include <limits>
#include <mutex>

#include "core/error.h"
#include "core/logging.h"
#include "sim/scene_primitives.h"

namespace footscan {

namespace {

void OnEmbreeError(void* /*user*/, RTCError code, const char* message) {
  FOOTSCAN_LOG_ERROR("sim", "Embree error {}: {}", static_cast<int>(code),
                     message ? message : "");
}

// One Embree device per process, shared by every scene (creating one costs milliseconds).
RTCDevice SharedDevice() {
  static std::once_flag once;
  static RTCDevice device = nullptr;
  std::call_once(once, [] {
    device = rtcNewDevice(nullptr);
    if (device == nullptr) {
      throw Error(fmt::format("Embree: rtcNewDevice failed (error {}); check that the CPU "
                              "supports SSE2 and libembree3 is installed",
                              static_cast<int>(rtcGetDeviceError(nullptr))));
    }
    rtcSetDeviceErrorFunction(device, OnEmbreeError, nullptr);
  });
  return device;
}

void InitRay(RTCRay* ray, const Eigen::Vector3d& origin, const Eigen::Vector3d& direction,
             double t_near, double t_far) {
  ray->org_x = static_cast<float>(origin.x());
  ray->org_y = static_cast<float>(origin.y());
  ray->org_z = static_cast<float>(origin.z());
  ray->dir_x = static_cast<float>(direction.x());
  ray->dir_y = static_cast<float>(direction.y());
  ray->dir_z = static_cast<float>(direction.z());
  ray->tnear = static_cast<float>(t_near);
  ray->tfar = std::isfinite(t_far) ? static_cast<float>(t_far)
                                   : std::numeric_limits<float>::infinity();
  ray->mask = 0xFFFFFFFFu;
  ray->flags = 0;
  ray->time = 0.0f;
  ray->id = 0;
}

// Lane `lane` of a ray packet, as InitRay does for one ray.
void SetRay16(RTCRay16* r, int lane, const Eigen::Vector3d& origin,
              const Eigen::Vector3d& direction, double t_near, double t_far) {
  r->org_x[lane] = static_cast<float>(origin.x());
  r->org_y[lane] = static_cast<float>(origin.y());
  r->org_z[lane] = static_cast<float>(origin.z());
  r->dir_x[lane] = static_cast<float>(direction.x());
  r->dir_y[lane] = static_cast<float>(direction.y());
  r->dir_z[lane] = static_cast<float>(direction.z());
  r->tnear[lane] = static_cast<float>(t_near);
  r->tfar[lane] = std::isfinite(t_far) ? static_cast<float>(t_far)
                                       : std::numeric_limits<float>::infinity();
  r->mask[lane] = 0xFFFFFFFFu;
  r->flags[lane] = 0;
  r->time[lane] = 0.0f;
  r->id[lane] = static_cast<unsigned>(lane);
}

}  // namespace

struct EmbreeScene::Object {
  const SceneMesh* mesh = nullptr;
  const SceneSphere* sphere = nullptr;
  int mesh_index = -1;
  int sphere_index = -1;
  std::vector<Eigen::Vector3f> vertex_normals;  // smooth meshes only
};

void RayPacket16::Reset() {
  size = 0;
  for (int i = 0; i < 16; ++i) valid[i] = 0;
}

void RayPacket16::Set(int lane, const Eigen::Vector3d& origin,
                      const Eigen::Vector3d& direction, double t_near, double t_far) {
  SetRay16(&rays.ray, lane, origin, direction, t_near, t_far);
  rays.hit.geomID[lane] = RTC_INVALID_GEOMETRY_ID;
  rays.hit.instID[0][lane] = RTC_INVALID_GEOMETRY_ID;
  valid[lane] = -1;
  if (lane >= size) size = lane + 1;
}

void ShadowPacket16::Reset() {
  for (int i = 0; i < 16; ++i) valid[i] = 0;
}

void ShadowPacket16::Set(int lane, const Eigen::Vector3d& origin,
                         const Eigen::Vector3d& direction, double t_near, double t_far) {
  SetRay16(&rays, lane, origin, direction, t_near, t_far);
  valid[lane] = -1;
}

RayHit RayPacket16::Hit(int lane) const {
  RayHit hit;
  if (valid[lane] == 0 || rays.hit.geomID[lane] == RTC_INVALID_GEOMETRY_ID) return hit;
  hit.geometry = rays.hit.geomID[lane];
  hit.primitive = rays.hit.primID[lane];
  hit.u = rays.hit.u[lane];
  hit.v = rays.hit.v[lane];
  hit.distance = rays.ray.tfar[lane];
  hit.geometric_normal =
      Eigen::Vector3f(rays.hit.Ng_x[lane], rays.hit.Ng_y[lane], rays.hit.Ng_z[lane]);
  return hit;
}

EmbreeScene::EmbreeScene(const Scene& scene, const GlassPlate* plate) : scene_(scene) {
  scene.Check();
  device_ = SharedDevice();
  rtcRetainDevice(device_);
  rtc_scene_ = rtcNewScene(device_);
  rtcSetSceneFlags(rtc_scene_, RTC_SCENE_FLAG_ROBUST);
  // A high-quality BVH (SAH with spatial splits): a few ms more to build the ~13 k triangles of
  // a frameset, fewer nodes visited by its ~70 M rays. Hits do not depend on it.
  rtcSetSceneBuildQuality(rtc_scene_, RTC_BUILD_QUALITY_HIGH);
  for (size_t i = 0; i < scene.meshes.size(); ++i) AddMesh(scene.meshes[i], static_cast<int>(i));
  for (size_t i = 0; i < scene.spheres.size(); ++i) {
    AddSphere(scene.spheres[i], static_cast<int>(i));
  }
  if (scene.frame.enabled && plate != nullptr) {
    frame_mesh_ = std::make_unique<SceneMesh>(MakePlateFrameMesh(*plate, scene.frame));
    AddMesh(*frame_mesh_, -1);
  }
  rtcCommitScene(rtc_scene_);
  const RTCError error = rtcGetDeviceError(device_);
  if (error != RTC_ERROR_NONE) {
    throw Error(fmt::format("Embree: building the scene failed (error {}); the most likely "
                            "cause is running out of memory",
                            static_cast<int>(error)));
  }
}

EmbreeScene::~EmbreeScene() {
  if (rtc_scene_ != nullptr) rtcReleaseScene(rtc_scene_);
  if (device_ != nullptr) rtcReleaseDevice(device_);
}

void EmbreeScene::AddMesh(const SceneMesh& mesh, int mesh_index) {
  RTCGeometry geometry = rtcNewGeometry(device_, RTC_GEOMETRY_TYPE_TRIANGLE);
  const size_t num_vertices = static_cast<size_t>(mesh.vertices.rows());
  const size_t num_faces = static_cast<size_t>(mesh.faces.rows());
  auto* vertices = static_cast<float*>(rtcSetNewGeometryBuffer(
      geometry, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, 3 * sizeof(float), num_vertices));
  auto* indices = static_cast<unsigned*>(rtcSetNewGeometryBuffer(
      geometry, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 3 * sizeof(unsigned), num_faces));
  for (size_t v = 0; v < num_vertices; ++v) {
    for (int c = 0; c < 3; ++c) {
      vertices[3 * v + c] = static_cast<float>(mesh.vertices(static_cast<Eigen::Index>(v), c));
    }
  }
  for (size_t f = 0; f < num_faces; ++f) {
    for (int c = 0; c < 3; ++c) {
      indices[3 * f + c] = static_cast<unsigned>(mesh.faces(static_cast<Eigen::Index>(f), c));
    }
  }
  rtcCommitGeometry(geometry);
  const unsigned id = rtcAttachGeometry(rtc_scene_, geometry);
  rtcReleaseGeometry(geometry);

  auto object = std::make_unique<Object>();
  object->mesh = &mesh;
  object->mesh_index = mesh_index;
  if (mesh.smooth_shading) {
    // Area-weighted vertex normals (the cross product's length is twice the area).
    std::vector<Eigen::Vector3d> sums(num_vertices, Eigen::Vector3d::Zero());
    for (size_t f = 0; f < num_faces; ++f) {
      const auto face = mesh.faces.row(static_cast<Eigen::Index>(f));
      const Eigen::Vector3d a = mesh.vertices.row(face(0)).transpose();
      const Eigen::Vector3d b = mesh.vertices.row(face(1)).transpose();
      const Eigen::Vector3d c = mesh.vertices.row(face(2)).transpose();
      const Eigen::Vector3d n = (b - a).cross(c - a);
      for (int k = 0; k < 3; ++k) sums[static_cast<size_t>(face(k))] += n;
    }
    object->vertex_normals.resize(num_vertices);
    for (size_t v = 0; v < num_vertices; ++v) {
      object->vertex_normals[v] = sums[v].normalized().cast<float>();
    }
  }
  if (id >= objects_.size()) objects_.resize(id + 1);
  objects_[id] = std::move(object);
  num_triangles_ += num_faces;
}

void EmbreeScene::AddSphere(const SceneSphere& sphere, int sphere_index) {
  RTCGeometry geometry = rtcNewGeometry(device_, RTC_GEOMETRY_TYPE_SPHERE_POINT);
  auto* point = static_cast<float*>(rtcSetNewGeometryBuffer(
      geometry, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT4, 4 * sizeof(float), 1));
  point[0] = static_cast<float>(sphere.center.x());
  point[1] = static_cast<float>(sphere.center.y());
  point[2] = static_cast<float>(sphere.center.z());
  point[3] = static_cast<float>(sphere.radius_m);
  rtcCommitGeometry(geometry);
  const unsigned id = rtcAttachGeometry(rtc_scene_, geometry);
  rtcReleaseGeometry(geometry);
  auto object = std::make_unique<Object>();
  object->sphere = &sphere;
  object->sphere_index = sphere_index;
  if (id >= objects_.size()) objects_.resize(id + 1);
  objects_[id] = std::move(object);
}

RayHit EmbreeScene::Intersect(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction,
                              double t_near, double t_far, bool coherent) const {
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  if (coherent) context.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
  RTCRayHit ray_hit;
  InitRay(&ray_hit.ray, origin, direction, t_near, t_far);
  ray_hit.hit.geomID = RTC_INVALID_GEOMETRY_ID;
  ray_hit.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
  rtcIntersect1(rtc_scene_, &context, &ray_hit);
  RayHit hit;
  if (ray_hit.hit.geomID == RTC_INVALID_GEOMETRY_ID) return hit;
  hit.geometry = ray_hit.hit.geomID;
  hit.primitive = ray_hit.hit.primID;
  hit.u = ray_hit.hit.u;
  hit.v = ray_hit.hit.v;
  hit.distance = ray_hit.ray.tfar;
  hit.geometric_normal = Eigen::Vector3f(ray_hit.hit.Ng_x, ray_hit.hit.Ng_y, ray_hit.hit.Ng_z);
  return hit;
}

void EmbreeScene::Intersect(RayPacket16* packet, bool coherent) const {
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  if (coherent) context.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
  rtcIntersect16(packet->valid, rtc_scene_, &context, &packet->rays);
}

bool EmbreeScene::Occluded(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction,
                           double t_near, double t_far) const {
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  RTCRay ray;
  InitRay(&ray, origin, direction, t_near, t_far);
  rtcOccluded1(rtc_scene_, &context, &ray);
  return ray.tfar < 0.0f;  // Embree sets tfar to -inf when occluded
}

void EmbreeScene::Occluded(ShadowPacket16* packet, bool coherent) const {
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  if (coherent) context.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
  rtcOccluded16(packet->valid, rtc_scene_, &context, &packet->rays);
}

SurfacePoint EmbreeScene::Identify(const RayHit& hit) const {
  SurfacePoint surface;
  if (!hit.hit() || hit.geometry >= objects_.size() || !objects_[hit.geometry]) return surface;
  const Object& object = *objects_[hit.geometry];
  surface.mesh_index = object.mesh_index;
  surface.sphere_index = object.sphere_index;
  surface.foreground =
      object.sphere != nullptr ? object.sphere->foreground : object.mesh->foreground;
  return surface;
}

SurfacePoint EmbreeScene::Surface(const RayHit& hit, const Eigen::Vector3d& point,
                                  const Eigen::Vector3d& ray_direction) const {
  SurfacePoint surface;
  if (!hit.hit() || hit.geometry >= objects_.size() || !objects_[hit.geometry]) return surface;
  const Object& object = *objects_[hit.geometry];
  surface.mesh_index = object.mesh_index;
  surface.sphere_index = object.sphere_index;
  Eigen::Vector3d normal;
  if (object.sphere != nullptr) {
    normal = (point - object.sphere->center).normalized();
    surface.albedo = object.sphere->albedo;
    surface.foreground = object.sphere->foreground;
  } else {
    const SceneMesh& mesh = *object.mesh;
    const auto face = mesh.faces.row(hit.primitive);
    const double w1 = hit.u, w2 = hit.v, w0 = 1.0 - w1 - w2;
    if (!object.vertex_normals.empty()) {
      normal = (w0 * object.vertex_normals[face(0)] + w1 * object.vertex_normals[face(1)] +
                w2 * object.vertex_normals[face(2)])
                   .cast<double>()
                   .normalized();
    } else {
      normal = hit.geometric_normal.cast<double>().normalized();
    }
    if (mesh.albedo_function) {
      surface.albedo = mesh.albedo_function(point);
    } else if (!mesh.vertex_albedo.empty()) {
      surface.albedo = w0 * mesh.vertex_albedo[face(0)] + w1 * mesh.vertex_albedo[face(1)] +
                       w2 * mesh.vertex_albedo[face(2)];
    } else {
      surface.albedo = mesh.albedo;
    }
    surface.foreground = mesh.foreground;
  }
  // Two-sided shading: the normal faces the viewer.
  surface.normal = normal.dot(ray_direction) > 0.0 ? Eigen::Vector3d(-normal) : normal;
  return surface;
}

}  // namespace footscan
