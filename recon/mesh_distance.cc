#include "recon/mesh_distance.h"

#include <embree3/rtcore.h>
#include <Eigen/Geometry>
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <random>

#include "core/error.h"
#include "core/options.h"
#include "core/parallel.h"

namespace footscan {
namespace {

// Closest point to p on triangle abc (Ericson 2005, 5.1.5, Voronoi regions).
Eigen::Vector3d ClosestOnTriangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                                  const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
  const Eigen::Vector3d ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) return a;
  const Eigen::Vector3d bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) return b;
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) return a + d1 / (d1 - d3) * ab;
  const Eigen::Vector3d cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) return c;
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) return a + d2 / (d2 - d6) * ac;
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) {
    return b + (d4 - d3) / ((d4 - d3) + (d5 - d6)) * (c - b);
  }
  const double denom = 1.0 / (va + vb + vc);
  return a + ab * (vb * denom) + ac * (vc * denom);
}

struct PointQueryState {
  const VertexMatrix* vertices;
  const FaceMatrix* faces;
  Eigen::Vector3d query;
  ClosestPoint best;
};

bool PointQueryCallback(RTCPointQueryFunctionArguments* args) {
  auto* state = static_cast<PointQueryState*>(args->userPtr);
  const int f = static_cast<int>(args->primID);
  const auto& faces = *state->faces;
  const auto& v = *state->vertices;
  const Eigen::Vector3d q = ClosestOnTriangle(state->query, v.row(faces(f, 0)).transpose(),
                                              v.row(faces(f, 1)).transpose(),
                                              v.row(faces(f, 2)).transpose());
  const double d = (q - state->query).norm();
  if (d < state->best.distance) {
    state->best = {q, d, f};
    args->query->radius = static_cast<float>(d);
    return true;
  }
  return false;
}

}  // namespace

struct MeshDistanceQuery::Embree {
  RTCDevice device = nullptr;
  RTCScene scene = nullptr;
  ~Embree() {
    if (scene) rtcReleaseScene(scene);
    if (device) rtcReleaseDevice(device);
  }
};

MeshDistanceQuery::MeshDistanceQuery(const TriMesh& mesh)
    : MeshDistanceQuery(MeshVertices(mesh), MeshFaces(mesh)) {}

MeshDistanceQuery::MeshDistanceQuery(const VertexMatrix& vertices, const FaceMatrix& faces)
    : vertices_(vertices), faces_(faces), embree_(std::make_unique<Embree>()) {
  if (faces.rows() == 0) throw InvalidArgument("MeshDistanceQuery: the mesh has no triangles");
  if (faces.minCoeff() < 0 || faces.maxCoeff() >= vertices.rows()) {
    throw InvalidArgument(fmt::format("MeshDistanceQuery: face indices must be in [0, {})",
                                      vertices.rows()));
  }
  embree_->device = rtcNewDevice(nullptr);
  if (!embree_->device) throw Error("MeshDistanceQuery: Embree could not create a device");
  embree_->scene = rtcNewScene(embree_->device);
  RTCGeometry geometry = rtcNewGeometry(embree_->device, RTC_GEOMETRY_TYPE_TRIANGLE);
  auto* v = static_cast<float*>(rtcSetNewGeometryBuffer(geometry, RTC_BUFFER_TYPE_VERTEX, 0,
                                                        RTC_FORMAT_FLOAT3, 3 * sizeof(float),
                                                        static_cast<size_t>(vertices.rows())));
  for (Eigen::Index i = 0; i < vertices.rows(); ++i)
    for (int k = 0; k < 3; ++k) v[3 * i + k] = static_cast<float>(vertices(i, k));
  auto* t = static_cast<unsigned*>(rtcSetNewGeometryBuffer(geometry, RTC_BUFFER_TYPE_INDEX, 0,
                                                           RTC_FORMAT_UINT3, 3 * sizeof(unsigned),
                                                           static_cast<size_t>(faces.rows())));
  for (Eigen::Index f = 0; f < faces.rows(); ++f)
    for (int k = 0; k < 3; ++k) t[3 * f + k] = static_cast<unsigned>(faces(f, k));
  rtcCommitGeometry(geometry);
  rtcAttachGeometry(embree_->scene, geometry);
  rtcReleaseGeometry(geometry);
  rtcCommitScene(embree_->scene);
}

MeshDistanceQuery::~MeshDistanceQuery() = default;

ClosestPoint MeshDistanceQuery::Closest(const Eigen::Vector3d& point, double max_distance_m) const {
  PointQueryState state{&vertices_, &faces_, point, {}};
  state.best.distance = max_distance_m;
  RTCPointQuery query;
  query.x = static_cast<float>(point.x());
  query.y = static_cast<float>(point.y());
  query.z = static_cast<float>(point.z());
  query.radius = std::isfinite(max_distance_m) ? static_cast<float>(max_distance_m)
                                               : std::numeric_limits<float>::infinity();
  query.time = 0.0f;
  RTCPointQueryContext context;
  rtcInitPointQueryContext(&context);
  rtcPointQuery(embree_->scene, &query, &context, PointQueryCallback, &state);
  return state.best;
}

std::optional<MeshRayHit> MeshDistanceQuery::Intersect(const Eigen::Vector3d& origin,
                                                       const Eigen::Vector3d& direction,
                                                       double t_near, double t_far) const {
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  RTCRayHit ray{};
  ray.ray.org_x = static_cast<float>(origin.x());
  ray.ray.org_y = static_cast<float>(origin.y());
  ray.ray.org_z = static_cast<float>(origin.z());
  ray.ray.dir_x = static_cast<float>(direction.x());
  ray.ray.dir_y = static_cast<float>(direction.y());
  ray.ray.dir_z = static_cast<float>(direction.z());
  ray.ray.tnear = static_cast<float>(t_near);
  ray.ray.tfar = std::isfinite(t_far) ? static_cast<float>(t_far)
                                      : std::numeric_limits<float>::infinity();
  ray.ray.mask = 0xFFFFFFFFu;
  ray.hit.geomID = RTC_INVALID_GEOMETRY_ID;
  rtcIntersect1(embree_->scene, &context, &ray);
  if (ray.hit.geomID == RTC_INVALID_GEOMETRY_ID) return std::nullopt;
  MeshRayHit hit;
  hit.face = static_cast<int>(ray.hit.primID);
  const Eigen::Vector3d a = vertices_.row(faces_(hit.face, 0)), b = vertices_.row(faces_(hit.face, 1)),
                        c = vertices_.row(faces_(hit.face, 2));
  // Refine the hit in double precision against the triangle's plane.
  const Eigen::Vector3d n = (b - a).cross(c - a).normalized();
  const double denom = n.dot(direction);
  hit.distance = std::abs(denom) > 1e-12 ? n.dot(a - origin) / denom : ray.ray.tfar;
  hit.point = origin + hit.distance * direction;
  hit.normal = n;
  return hit;
}

std::string DistanceStats::BriefReport() const {
  return fmt::format("median {:.3f} mm, p95 {:.3f} mm, mean {:.3f} mm, max {:.3f} mm (n = {})",
                     median_m * 1e3, p95_m * 1e3, mean_m * 1e3, max_m * 1e3, count);
}

DistanceStats ComputeDistanceStats(std::vector<double> d) {
  DistanceStats stats;
  stats.count = d.size();
  if (d.empty()) return stats;
  auto quantile = [&](double q) {
    const size_t k = std::min(d.size() - 1, static_cast<size_t>(q * static_cast<double>(d.size())));
    std::nth_element(d.begin(), d.begin() + static_cast<std::ptrdiff_t>(k), d.end());
    return d[k];
  };
  stats.median_m = quantile(0.5);
  stats.p95_m = quantile(0.95);
  stats.mean_m = std::accumulate(d.begin(), d.end(), 0.0) / static_cast<double>(d.size());
  stats.max_m = *std::max_element(d.begin(), d.end());
  return stats;
}

std::vector<Eigen::Vector3d> SampleSurface(const VertexMatrix& vertices, const FaceMatrix& faces,
                                           size_t count, uint64_t seed) {
  std::vector<double> cumulative(static_cast<size_t>(faces.rows()));
  double total = 0.0;
  for (Eigen::Index f = 0; f < faces.rows(); ++f) {
    const Eigen::Vector3d a = vertices.row(faces(f, 0)), b = vertices.row(faces(f, 1)),
                          c = vertices.row(faces(f, 2));
    total += 0.5 * (b - a).cross(c - a).norm();
    cumulative[static_cast<size_t>(f)] = total;
  }
  std::vector<Eigen::Vector3d> points;
  if (faces.rows() == 0 || total <= 0.0) return points;
  std::mt19937_64 random(seed);
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  points.reserve(count);
  for (size_t i = 0; i < count; ++i) {
    const double r = uniform(random) * total;
    const auto f = static_cast<Eigen::Index>(
        std::min<size_t>(std::lower_bound(cumulative.begin(), cumulative.end(), r) -
                             cumulative.begin(),
                         cumulative.size() - 1));
    double u = uniform(random), v = uniform(random);
    if (u + v > 1.0) u = 1.0 - u, v = 1.0 - v;  // fold into the triangle
    const Eigen::Vector3d a = vertices.row(faces(f, 0)), b = vertices.row(faces(f, 1)),
                          c = vertices.row(faces(f, 2));
    points.push_back(a + u * (b - a) + v * (c - a));
  }
  return points;
}

std::vector<Eigen::Vector3d> SampleSurface(const TriMesh& mesh, size_t count, uint64_t seed) {
  return SampleSurface(MeshVertices(mesh), MeshFaces(mesh), count, seed);
}

std::vector<double> DistancesToMesh(const MeshDistanceQuery& mesh,
                                    const std::vector<Eigen::Vector3d>& points) {
  std::vector<double> distances(points.size());
  ParallelFor(0, points.size(), [&](size_t i) { distances[i] = mesh.Closest(points[i]).distance; },
              256);
  return distances;
}

void MeshComparisonOptions::Check() const {
  OptionChecker check("MeshComparisonOptions");
  check.Greater("num_samples", num_samples, size_t{0});
  check.Greater("completeness_threshold_m", completeness_threshold_m, 0.0);
}

std::string MeshComparison::BriefReport() const {
  return fmt::format("accuracy {}; completeness {:.1f} %", accuracy.BriefReport(),
                     100.0 * completeness);
}

MeshComparison CompareMeshes(const TriMesh& scan, const TriMesh& truth,
                             const MeshComparisonOptions& options) {
  options.Check();
  const MeshDistanceQuery scan_query(scan), truth_query(truth);
  MeshComparison result;
  result.accuracy = ComputeDistanceStats(DistancesToMesh(
      truth_query, SampleSurface(scan_query.vertices(), scan_query.faces(), options.num_samples,
                                 options.seed)));
  const std::vector<double> back = DistancesToMesh(
      scan_query, SampleSurface(truth_query.vertices(), truth_query.faces(), options.num_samples,
                                options.seed + 1));
  result.completeness =
      static_cast<double>(std::count_if(back.begin(), back.end(), [&](double d) {
        return d <= options.completeness_threshold_m;
      })) /
      static_cast<double>(back.size());
  result.truth_to_scan = ComputeDistanceStats(back);
  return result;
}

}  // namespace footscan
