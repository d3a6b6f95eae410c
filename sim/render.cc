#include "sim/render.h"

#include <fmt/format.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <limits>
#include <memory>
#include <vector>

#include "core/error.h"
#include "core/logging.h"
#include "core/options.h"
#include "core/parallel.h"
#include "sim/embree_scene.h"
#include "sim/render_camera_rays.h"
#include "sim/render_random.h"
#include "sim/render_trace.h"

namespace footscan {

void RenderOptions::Check() const {
  OptionChecker check("RenderOptions");
  check.InRange("samples_per_axis", samples_per_axis, 1, 64);
  check.InRange("ray_table_spacing_px", ray_table_spacing_px, 1, 64);
  sensor.Check();
}

std::string RenderSummary::BriefReport() const {
  return fmt::format("{} cameras, {} triangles, {:.1f} M primary rays, {:.1f} M shadow rays in "
                     "{:.2f} s (BVH {:.3f} s)",
                     num_cameras, num_triangles, primary_rays * 1e-6, shadow_rays * 1e-6,
                     render_seconds, build_seconds);
}

namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
constexpr int kPacketSize = 16;
static_assert(kPacketSize <= SceneTracer::kMaxBatch);

// Traces rays from one origin (a camera centre) in 16-ray packets (rtcIntersect16): the first
// segments of all rays, then the continuations of the rays that were refracted through the
// plate (a parallel slab is crossed at most once). `ray(i, &direction)` makes ray i of `count`;
// `done(start, lanes, paths)` receives the paths of rays start .. start + lanes - 1; both are
// called in order of i, once per ray (`done` receives each packet's start). The glass entry
// of the first segments uses the origin's constants (SceneTracer::GlassOrigin), and first
// segments from below the plate that certainly hit nothing (ClearBelowGlass) are not sent to
// Embree: the same results, fewer queries.
template <typename MakeRay, typename Done>
void TraceInPackets(const EmbreeScene& embree, const SceneTracer& tracer,
                    const SceneTracer::GlassOrigin& from, int count, const MakeRay& ray,
                    const Done& done) {
  constexpr double kSlack = SceneTracer::kGlassContactSlack;
  constexpr double kRestart = SceneTracer::kRestartOffset;
  const Eigen::Vector3d& origin = from.origin;
  RayPacket16 first, second;
  Eigen::Vector3d directions[kPacketSize];
  Eigen::Vector3d exits[kPacketSize], refracted[kPacketSize];
  bool through_glass[kPacketSize], escaped_below[kPacketSize];
  PathHit paths[kPacketSize];
  for (int start = 0; start < count; start += kPacketSize) {
    const int lanes = std::min(kPacketSize, count - start);
    first.Reset();
    second.Reset();
    bool any_query = false;
    for (int lane = 0; lane < lanes; ++lane) {
      ray(start + lane, &directions[lane]);
      const double t_glass = tracer.GlassEntry(from, directions[lane]);
      first.Set(lane, origin, directions[lane], 0.0, t_glass + kSlack);
      if (from.side < 0 && tracer.ClearBelowGlass(origin, directions[lane], t_glass)) {
        first.valid[lane] = 0;  // a miss, tfar as set (what Embree leaves for a miss)
      } else {
        any_query = true;
      }
    }
    if (any_query) embree.Intersect(&first, /*coherent=*/true);
    bool any_glass = false;
    for (int lane = 0; lane < lanes; ++lane) {
      through_glass[lane] = false;
      const RayHit hit = first.Hit(lane);
      escaped_below[lane] = false;
      if (hit.hit() || !std::isfinite(first.rays.ray.tfar[lane])) continue;
      if (tracer.EscapesBelow(origin, directions[lane], first.rays.ray.tfar[lane] - kSlack)) {
        escaped_below[lane] = true;
        continue;
      }
      if (tracer.PassGlass(origin, directions[lane], &exits[lane], &refracted[lane])) {
        through_glass[lane] = any_glass = true;
        const Eigen::Vector3d restart = exits[lane] - kRestart * refracted[lane];
        second.Set(lane, restart, refracted[lane], 0.0,
                   tracer.GlassEntry(restart, refracted[lane]) + kSlack);
      }
    }
    if (any_glass) embree.Intersect(&second, /*coherent=*/true);
    for (int lane = 0; lane < lanes; ++lane) {
      PathHit& path = paths[lane];
      path = PathHit();
      if (through_glass[lane]) {
        path.hit = second.Hit(lane);
        path.direction = refracted[lane];
        path.segment_origin = exits[lane];
        path.point = exits[lane] + (path.hit.distance - kRestart) * refracted[lane];
        path.depth_m = path.hit.distance - kRestart;
        path.transmittance = tracer.scene().glass_transmittance;
        path.glass_passes = 1;
      } else {
        path.hit = first.Hit(lane);
        path.direction = directions[lane];
        path.segment_origin = origin;
        path.point = origin + path.hit.distance * directions[lane];
        path.depth_m = path.hit.distance;
        if (escaped_below[lane]) {
          path.transmittance = tracer.scene().glass_transmittance;
          path.glass_passes = 1;
        }
      }
    }
    done(start, lanes, paths);
  }
}

struct Counters {
  std::atomic<size_t> primary_rays{0};
  std::atomic<size_t> shadow_rays{0};
};

void AllocateGroundTruth(int width, int height, const RenderOptions& options,
                         CameraRender* render) {
  if (options.ground_truth || options.hit_ids) {
    render->depth_m = cv::Mat1f(height, width);  // every pixel is written in pass 1
    render->mask = Image(ImageFormat{width, height, 1, SampleType::kU8});
  }
  if (options.hit_ids) {
    render->mesh_index = cv::Mat1i(height, width, -1);
    render->triangle = cv::Mat1i(height, width, -1);
    render->barycentric = cv::Mat2f(height, width, cv::Vec2f(0.0f, 0.0f));
    render->point_in_world = cv::Mat3f(height, width, cv::Vec3f(kNaN, kNaN, kNaN));
  }
}

void StoreGroundTruth(const EmbreeScene& embree, const PathHit& path, int x, int y,
                      const RenderOptions& options, CameraRender* render) {
  uint8_t mask = 0;
  render->depth_m(y, x) = kNaN;
  if (path.hit.hit()) {
    const SurfacePoint surface = embree.Identify(path.hit);
    render->depth_m(y, x) = static_cast<float>(path.depth_m);
    mask = surface.foreground ? 255 : 0;
    if (options.hit_ids) {
      if (surface.mesh_index >= 0) {
        render->mesh_index(y, x) = surface.mesh_index;
        render->triangle(y, x) = static_cast<int>(path.hit.primitive);
        render->barycentric(y, x) = cv::Vec2f(path.hit.u, path.hit.v);
      }
      render->point_in_world(y, x) = cv::Vec3f(static_cast<float>(path.point.x()),
                                                static_cast<float>(path.point.y()),
                                                static_cast<float>(path.point.z()));
    }
  }
  render->mask.Row(y)[x] = mask;
}

CameraRender RenderOneCamera(const EmbreeScene& embree, const SceneTracer& tracer,
                             const RigCamera& camera, const RenderOptions& options,
                             Counters* counters) {
  const PinholeCamera pinhole = camera.Pinhole();
  const std::shared_ptr<const CameraRayTable> shared_table =
      SharedCameraRayTable(pinhole, options.ray_table_spacing_px);
  const CameraRayTable& table = *shared_table;
  const Eigen::Matrix3d world_from_cam = camera.cam_from_world.rotation.inverse().toRotationMatrix();
  const SceneTracer::GlassOrigin from = tracer.PrepareGlassOrigin(camera.center_in_world());
  const int width = camera.width, height = camera.height;
  const int n = options.samples_per_axis, samples = n * n;
  const double inverse_n = 1.0 / n;
  const uint64_t camera_seed =
      render_random::Hash(options.seed, options.frame_index, camera.id);

  CameraRender render;
  render.camera_id = camera.id;
  render.camera_name = camera.name;
  cv::Mat1f signal(height, width);  // every pixel is written in pass 2
  AllocateGroundTruth(width, height, options, &render);
  const double gain = options.sensor.gain_dn / samples;

  // The unit ray through sensor position (u, v); one reciprocal instead of three divisions.
  auto direction_at = [&](double u, double v) {
    const Eigen::Vector2d xy = table.Normalized(u, v);
    const Eigen::Vector3d d = world_from_cam * Eigen::Vector3d(xy.x(), xy.y(), 1.0);
    return Eigen::Vector3d(d * (1.0 / d.norm()));
  };

  // Pass 1: one ray through every pixel centre (ground truth, and the class of what it sees).
  // A pixel whose centre and four neighbours' centres all see the background through the same
  // number of glass passes sees only background: the 4 neighbour centres span a diamond that
  // contains the pixel's footprint, and a straight edge entering the footprint would contain
  // one of the diamond's corners. Such pixels take the background radiance without sampling.
  constexpr uint8_t kHitSomething = 255;
  cv::Mat1b centre_class(height, width);  // kHitSomething, else: glass passes of a miss
  // What a miss returns (SceneTracer::Radiance): the room, through the plate at most once.
  const double background_radiance[2] = {
      tracer.scene().background_radiance,
      tracer.scene().background_radiance * tracer.scene().glass_transmittance};
  // In tiles of 4 x 4 pixels, one packet each: more coherent than 16 pixels of one row, so
  // Embree's packet traversal visits fewer nodes. Rays and results do not depend on it.
  constexpr int kTile = 4;
  const size_t bands = static_cast<size_t>((height + kTile - 1) / kTile);
  ParallelForRange(0, bands, [&](size_t band_begin, size_t band_end) {
    std::vector<int> tile_x, tile_y;  // the band's pixels in tile order
    tile_x.reserve(static_cast<size_t>(kTile * width));
    tile_y.reserve(static_cast<size_t>(kTile * width));
    for (size_t band = band_begin; band < band_end; ++band) {
      const int y0 = static_cast<int>(band) * kTile, y1 = std::min(y0 + kTile, height);
      tile_x.clear();
      tile_y.clear();
      for (int x0 = 0; x0 < width; x0 += kTile) {
        for (int y = y0; y < y1; ++y) {
          for (int x = x0; x < std::min(x0 + kTile, width); ++x) {
            tile_x.push_back(x);
            tile_y.push_back(y);
          }
        }
      }
      TraceInPackets(
          embree, tracer, from, static_cast<int>(tile_x.size()),
          [&](int i, Eigen::Vector3d* direction) {
            *direction = direction_at(tile_x[i], tile_y[i]);
          },
          [&](int start, int lanes, const PathHit* paths) {
            for (int lane = 0; lane < lanes; ++lane) {
              const PathHit& path = paths[lane];
              const int x = tile_x[start + lane], y = tile_y[start + lane];
              if (options.ground_truth || options.hit_ids) {
                StoreGroundTruth(embree, path, x, y, options, &render);
              }
              centre_class(y, x) = !path.hit.hit() && path.glass_passes < 2
                                       ? static_cast<uint8_t>(path.glass_passes)
                                       : kHitSomething;
            }
          });
      counters->primary_rays += tile_x.size();
    }
  }, /*grain=*/1);
  auto only_background = [&](int x, int y) {
    const uint8_t c = centre_class(y, x);
    if (c == kHitSomething) return false;
    if (x > 0 && centre_class(y, x - 1) != c) return false;
    if (x + 1 < width && centre_class(y, x + 1) != c) return false;
    if (y > 0 && centre_class(y - 1, x) != c) return false;
    return y + 1 >= height || centre_class(y + 1, x) == c;
  };

  // Pass 2: the stratified samples of every other pixel. Sample s of a pixel lies in the cell
  // (s % n, s / n) of its n x n grid.
  std::vector<uint64_t> sample_mix(static_cast<size_t>(samples));
  std::vector<int> cell_x(static_cast<size_t>(samples)), cell_y(static_cast<size_t>(samples));
  for (int s = 0; s < samples; ++s) {
    sample_mix[s] = render_random::Mix(static_cast<uint64_t>(s));
    cell_x[s] = s % n;
    cell_y[s] = s / n;
  }
  ParallelForRange(0, static_cast<size_t>(height), [&](size_t row_begin, size_t row_end) {
    size_t shadow_rays = 0, primary_rays = 0;
    std::vector<int> sampled;
    std::vector<uint64_t> pixel_keys;  // Hash(camera_seed, pixel) of the sampled pixels
    sampled.reserve(static_cast<size_t>(width));
    pixel_keys.reserve(static_cast<size_t>(width));
    for (int y = static_cast<int>(row_begin); y < static_cast<int>(row_end); ++y) {
      float* out = signal[y];
      sampled.clear();
      for (int x = 0; x < width; ++x) {
        if (only_background(x, y)) {
          out[x] = static_cast<float>(options.sensor.gain_dn * background_radiance[centre_class(y, x)]);
        } else {
          out[x] = 0.0f;
          sampled.push_back(x);
        }
      }
      pixel_keys.resize(sampled.size());
      for (size_t p = 0; p < sampled.size(); ++p) {
        pixel_keys[p] =
            render_random::Hash(camera_seed, static_cast<uint64_t>(y) * width + sampled[p]);
      }
      const int count = static_cast<int>(sampled.size()) * samples;
      // TraceInPackets makes and finishes the rays in order: (pixel, sample) counters instead
      // of divisions.
      size_t ray_pixel = 0, done_pixel = 0;
      int ray_sample = 0, done_sample = 0;
      TraceInPackets(
          embree, tracer, from, count,
          [&](int /*i*/, Eigen::Vector3d* direction) {
            const size_t p = ray_pixel;
            const int x = sampled[p], s = ray_sample;
            if (++ray_sample == samples) {
              ray_sample = 0;
              ++ray_pixel;
            }
            // = Hash(camera_seed, pixel, s) = Mix(Hash(camera_seed, pixel) ^ Mix(s)).
            const uint64_t key = render_random::Mix(pixel_keys[p] ^ sample_mix[s]);
            const double jx = render_random::UnitDouble(render_random::Mix(key));
            const double jy = render_random::UnitDouble(render_random::Mix(key + 1));
            *direction = direction_at(x - 0.5 + (cell_x[s] + jx) * inverse_n,
                                      y - 0.5 + (cell_y[s] + jy) * inverse_n);
          },
          [&](int /*start*/, int lanes, const PathHit* paths) {
            // Shadow rays of the packet's hits in 16-ray packets, one per light.
            double radiance[kPacketSize];
            tracer.RadianceBatch(paths, lanes, radiance, &shadow_rays);
            for (int lane = 0; lane < lanes; ++lane) {
              out[sampled[done_pixel]] += static_cast<float>(gain * radiance[lane]);
              if (++done_sample == samples) {
                done_sample = 0;
                ++done_pixel;
              }
            }
          });
      primary_rays += static_cast<size_t>(count);
    }
    counters->primary_rays += primary_rays;
    counters->shadow_rays += shadow_rays;
  }, /*grain=*/2);

  render.image = ApplySensor(signal, options.sensor, render_random::Hash(camera_seed, 0x5E7502));
  if (options.keep_signal) render.signal_dn = signal;
  return render;
}

}  // namespace

FramesetRender RenderCameras(const Scene& scene, const Rig& rig,
                             const std::vector<camera_id_t>& camera_ids,
                             const RenderOptions& options) {
  options.Check();
  rig.Check();
  const GlassPlate* plate = rig.plate ? &*rig.plate : nullptr;
  for (const Projector& projector : scene.projectors) {
    if (projector.role == CameraRole::kBelow && plate == nullptr) {
      throw InvalidArgument(fmt::format("Scene: projector '{}' is below the glass but rig '{}' "
                                        "has no plate; add the plate to the rig",
                                        projector.name, rig.name));
    }
  }
  std::vector<const RigCamera*> cameras;
  for (camera_id_t id : camera_ids) cameras.push_back(&rig.Camera(id));

  using Clock = std::chrono::steady_clock;
  const auto start = Clock::now();
  const EmbreeScene embree(scene, plate);
  const SceneTracer tracer(scene, embree, plate);
  const auto built = Clock::now();

  FramesetRender frameset;
  Counters counters;
  // Cameras in parallel as well as their rows (nested TBB loops), so that one camera's serial
  // parts (ray table, allocation) overlap another's tracing. Images do not depend on it.
  frameset.cameras.resize(cameras.size());
  ParallelFor(0, cameras.size(), [&](size_t i) {
    frameset.cameras[i] = RenderOneCamera(embree, tracer, *cameras[i], options, &counters);
  });
  RenderSummary& summary = frameset.summary;
  summary.num_cameras = cameras.size();
  summary.num_triangles = embree.num_triangles();
  summary.primary_rays = counters.primary_rays;
  summary.shadow_rays = counters.shadow_rays;
  summary.build_seconds = std::chrono::duration<double>(built - start).count();
  summary.render_seconds = std::chrono::duration<double>(Clock::now() - built).count();
  FOOTSCAN_LOG_DEBUG("sim", "rendered: {}", summary.BriefReport());
  return frameset;
}

FramesetRender RenderFrameset(const Scene& scene, const Rig& rig, const RenderOptions& options) {
  std::vector<camera_id_t> ids;
  for (const RigCamera& camera : rig.cameras) ids.push_back(camera.id);
  return RenderCameras(scene, rig, ids, options);
}

}  // namespace footscan
