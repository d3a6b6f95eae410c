#include "recon/colmap_backend.h"

#include <Eigen/Geometry>
#include <fmt/format.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <fcntl.h>

#include <cctype>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <sstream>

#include "core/error.h"
#include "core/file_util.h"
#include "core/image.h"
#include "core/logging.h"
#include "core/mesh_io.h"
#include "core/options.h"
#include "core/parallel.h"

extern char** environ;

namespace footscan {
namespace {

using Clock = std::chrono::steady_clock;
double Since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

// COLMAP's fusion back-projects depth-map pixel (col, row) through the image point
// (col + kPixelOffset, row + kPixelOffset) of the PINHOLE camera, whose principal point is in
// COLMAP's convention (pixel centres at +0.5, cx_colmap = cx_opencv + 0.5).
constexpr double kPixelOffset = 0.0;

struct View {
  std::string name;  // image file name
  camera_id_t camera_id = 0;
  int width = 0, height = 0;
  double fx = 0, fy = 0, cx = 0, cy = 0;  // COLMAP convention
  Rigid3d cam_from_world;
};

View MakeView(const RigCamera& camera, const DepthMap& map) {
  View view;
  std::string stem = map.pod.empty() ? fmt::format("cam{}", camera.id) : map.pod;
  for (char& c : stem) {
    if (!std::isalnum(static_cast<unsigned char>(c)) && c != '-' && c != '_') c = '_';
  }
  view.name = fmt::format("{}-{}.png", stem, camera.id);
  view.camera_id = camera.id;
  view.width = camera.width;
  view.height = camera.height;
  view.fx = camera.intrinsics.fx;
  view.fy = camera.intrinsics.fy;
  view.cx = camera.intrinsics.cx + 0.5;
  view.cy = camera.intrinsics.cy + 0.5;
  view.cam_from_world = camera.cam_from_world;
  return view;
}

// Splats the samples into the view: nearest pixel, depth on the sample's tangent plane, z-buffer.
size_t Splat(const View& view, const DepthMap& map, ColmapArray& depth, ColmapArray& normal) {
  depth = {view.width, view.height, 1, std::vector<float>(static_cast<size_t>(view.width) * view.height, 0.0f)};
  normal = {view.width, view.height, 3, std::vector<float>(depth.data.size() * 3, 0.0f)};
  const Eigen::Matrix3d rotation = view.cam_from_world.rotation.toRotationMatrix();
  size_t splatted = 0;
  for (const DepthSample& s : map.samples) {
    if (!s.point_in_world.allFinite()) continue;
    const Eigen::Vector3d p = view.cam_from_world * s.point_in_world.cast<double>();
    if (p.z() <= 0) continue;
    const double u = view.fx * p.x() / p.z() + view.cx, v = view.fy * p.y() / p.z() + view.cy;
    const int col = static_cast<int>(std::lround(u - kPixelOffset));
    const int row = static_cast<int>(std::lround(v - kPixelOffset));
    if (col < 0 || row < 0 || col >= view.width || row >= view.height) continue;
    const Eigen::Vector3d ray((col + kPixelOffset - view.cx) / view.fx,
                              (row + kPixelOffset - view.cy) / view.fy, 1.0);
    Eigen::Vector3d n = rotation * s.normal_in_world.cast<double>();
    if (n.squaredNorm() < 0.5) n = -ray.normalized();
    if (n.dot(ray) > 0) n = -n;
    double d = p.z();
    if (std::abs(n.dot(ray)) > 0.2 * ray.norm()) d = n.dot(p) / n.dot(ray);
    float& stored = depth.at(row, col);
    if (stored > 0.0f && stored <= d) continue;
    if (stored == 0.0f) ++splatted;
    stored = static_cast<float>(d);
    for (int c = 0; c < 3; ++c) normal.at(row, col, c) = static_cast<float>(n[c]);
  }
  return splatted;
}

void WriteSparseModel(const std::vector<View>& views, const std::filesystem::path& sparse) {
  std::ostringstream cameras, images;
  cameras << "# Camera list with one line of data per camera:\n"
             "#   CAMERA_ID, MODEL, WIDTH, HEIGHT, PARAMS[]\n";
  images << "# Image list with two lines of data per image:\n"
            "#   IMAGE_ID, QW, QX, QY, QZ, TX, TY, TZ, CAMERA_ID, NAME\n"
            "#   POINTS2D[] as (X, Y, POINT3D_ID)\n";
  for (size_t i = 0; i < views.size(); ++i) {
    const View& v = views[i];
    cameras << fmt::format("{} PINHOLE {} {} {:.17g} {:.17g} {:.17g} {:.17g}\n", i + 1, v.width,
                           v.height, v.fx, v.fy, v.cx, v.cy);
    const Eigen::Quaterniond& q = v.cam_from_world.rotation;
    const Eigen::Vector3d& t = v.cam_from_world.translation;
    images << fmt::format("{} {:.17g} {:.17g} {:.17g} {:.17g} {:.17g} {:.17g} {:.17g} {} {}\n\n",
                          i + 1, q.w(), q.x(), q.y(), q.z(), t.x(), t.y(), t.z(), i + 1, v.name);
  }
  WriteFileAtomic(sparse / "cameras.txt", cameras.str());
  WriteFileAtomic(sparse / "images.txt", images.str());
  WriteFileAtomic(sparse / "points3D.txt",
                  "# 3D point list with one line of data per point:\n"
                  "#   POINT3D_ID, X, Y, Z, R, G, B, ERROR, TRACK[] as (IMAGE_ID, POINT2D_IDX)\n");
}

std::string LogTail(const std::filesystem::path& log, size_t max_chars = 1500) {
  std::string text;
  try {
    text = ReadFileToString(log);
  } catch (const Error&) {
    return "(no log)";
  }
  return text.size() > max_chars ? "..." + text.substr(text.size() - max_chars) : text;
}

// Runs a command (no shell) with stdout and stderr into `log`; throws Error when it fails.
void RunCommand(const std::vector<std::string>& args, const std::filesystem::path& log) {
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, STDOUT_FILENO, log.c_str(),
                                   O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_adddup2(&actions, STDOUT_FILENO, STDERR_FILENO);
  posix_spawn_file_actions_addopen(&actions, STDIN_FILENO, "/dev/null", O_RDONLY, 0);
  std::vector<char*> argv;
  for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  std::string command;
  for (const std::string& a : args) command += (command.empty() ? "" : " ") + a;
  // COLMAP's Poisson mesher uses OpenMP, whose threads spin while they wait: on a loaded machine
  // that multiplies its run time many times over. Passive waiting costs nothing when idle.
  std::vector<char*> env;
  bool has_policy = false;
  for (char** e = environ; *e; ++e) {
    has_policy |= std::strncmp(*e, "OMP_WAIT_POLICY=", 16) == 0;
    env.push_back(*e);
  }
  static char kPassive[] = "OMP_WAIT_POLICY=PASSIVE";
  if (!has_policy) env.push_back(kPassive);
  env.push_back(nullptr);
  pid_t pid = 0;
  const int spawned = posix_spawnp(&pid, argv[0], &actions, nullptr, argv.data(), env.data());
  posix_spawn_file_actions_destroy(&actions);
  if (spawned != 0) {
    throw Error(fmt::format("cannot run '{}': {}; is COLMAP installed (tools/install-deps.sh "
                            "installs the Debian package colmap) or ColmapBackendOptions::"
                            "colmap_executable wrong?",
                            command, std::strerror(spawned)));
  }
  int status = 0;
  while (waitpid(pid, &status, 0) < 0) {
    if (errno != EINTR) throw Error(fmt::format("waiting for '{}' failed", command));
  }
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
    throw Error(fmt::format("'{}' failed ({}); the end of its log {}:\n{}", command,
                            WIFEXITED(status) ? fmt::format("exit status {}", WEXITSTATUS(status))
                                              : "killed by a signal",
                            log.string(), LogTail(log)));
  }
}

// The vertex count in a PLY header.
size_t PlyVertexCount(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw IoError(fmt::format("cannot open {}", path.string()));
  std::string line;
  while (std::getline(in, line) && line.rfind("end_header", 0) != 0) {
    if (line.rfind("element vertex ", 0) == 0) return std::stoull(line.substr(15));
  }
  throw ParseError(path.string(), "element vertex", "a PLY header with a vertex element");
}

// A fresh temporary directory, or the one the options name.
std::filesystem::path MakeWorkspaceDir(const ColmapBackendOptions& options, bool& temporary) {
  temporary = options.workspace_dir.empty();
  if (!temporary) {
    std::filesystem::create_directories(options.workspace_dir);
    return options.workspace_dir;
  }
  std::string pattern = (std::filesystem::temp_directory_path() / "footscan-colmap-XXXXXX").string();
  if (!mkdtemp(pattern.data())) throw IoError(fmt::format("cannot create {}", pattern));
  return pattern;
}

}  // namespace

void WriteColmapArray(const std::filesystem::path& path, const ColmapArray& array) {
  std::string bytes = fmt::format("{}&{}&{}&", array.width, array.height, array.channels);
  const size_t header = bytes.size();
  bytes.resize(header + array.data.size() * sizeof(float));
  std::memcpy(bytes.data() + header, array.data.data(), array.data.size() * sizeof(float));
  WriteFileAtomic(path, bytes);
}

ColmapArray ReadColmapArray(const std::filesystem::path& path) {
  const std::string bytes = ReadFileToString(path);
  ColmapArray array;
  size_t pos = 0;
  int* fields[3] = {&array.width, &array.height, &array.channels};
  const char* names[3] = {"width", "height", "channels"};
  for (int f = 0; f < 3; ++f) {
    const size_t amp = bytes.find('&', pos);
    if (amp == std::string::npos || amp == pos || amp - pos > 9) {
      throw ParseError(path.string(), names[f], "a decimal number followed by '&' in the header");
    }
    const std::string text = bytes.substr(pos, amp - pos);
    if (text.find_first_not_of("0123456789") != std::string::npos || std::stoi(text) <= 0) {
      throw ParseError(path.string(), names[f], fmt::format("a positive integer, got '{}'", text));
    }
    *fields[f] = std::stoi(text);
    pos = amp + 1;
  }
  const size_t count = static_cast<size_t>(array.width) * array.height * array.channels;
  if (bytes.size() - pos != count * sizeof(float)) {
    throw ParseError(path.string(), "data",
                     fmt::format("{} float32 values ({} x {} x {}), got {} bytes", count,
                                 array.width, array.height, array.channels, bytes.size() - pos));
  }
  array.data.resize(count);
  std::memcpy(array.data.data(), bytes.data() + pos, count * sizeof(float));
  return array;
}

void ColmapBackendOptions::Check() const {
  OptionChecker check("ColmapBackendOptions");
  check.NotEmpty("colmap_executable", colmap_executable);
  check.GreaterEqual("min_num_pixels", min_num_pixels, 1);
  check.Greater("max_reproj_error_px", max_reproj_error_px, 0.0);
  check.Greater("max_depth_error", max_depth_error, 0.0);
  check.Greater("max_normal_error_deg", max_normal_error_deg, 0.0);
  check.InRange("poisson_depth", poisson_depth, 5, 16);
  check.GreaterEqual("poisson_trim", poisson_trim, 0.0);
  cleanup.Check();
}

std::string ColmapBackendSummary::BriefReport() const {
  return fmt::format(
      "colmap: {} views, {} pixels -> {} fused points -> {} Poisson faces -> {} faces; {:.3f} s "
      "(write {:.3f}, stereo_fusion {:.3f}, poisson_mesher {:.3f}, read+cleanup {:.3f})",
      num_views, splatted_pixels, fused_points, poisson_faces, cleanup.output_faces, seconds,
      write_seconds, fusion_seconds, poisson_seconds, read_seconds);
}

size_t WriteColmapWorkspace(const Rig& rig, const std::vector<DepthMap>& depth_maps,
                            const std::filesystem::path& dir) {
  for (const char* sub : {"images", "sparse", "stereo/depth_maps", "stereo/normal_maps"}) {
    std::filesystem::create_directories(dir / sub);
  }
  std::vector<View> views;
  for (const DepthMap& map : depth_maps) views.push_back(MakeView(rig.Camera(map.camera_id), map));
  std::vector<size_t> splatted(views.size(), 0);
  ParallelFor(0, views.size(), [&](size_t i) {
    ColmapArray depth, normal;
    splatted[i] = Splat(views[i], depth_maps[i], depth, normal);
    WriteColmapArray(dir / "stereo/depth_maps" / (views[i].name + ".geometric.bin"), depth);
    WriteColmapArray(dir / "stereo/normal_maps" / (views[i].name + ".geometric.bin"), normal);
    const Image grey(ImageFormat{views[i].width, views[i].height, 1, SampleType::kU8});
    std::memset(grey.data(), 128, grey.view().SizeBytes());
    WriteImage(dir / "images" / views[i].name, grey.view());
  });
  WriteSparseModel(views, dir / "sparse");
  std::string cfg;
  for (const View& v : views) cfg += v.name + "\n";
  WriteFileAtomic(dir / "stereo/fusion.cfg", cfg);
  size_t total = 0;
  for (size_t s : splatted) total += s;
  return total;
}

ColmapResult RunColmapBackend(const Rig& rig, const std::vector<DepthMap>& depth_maps,
                              const ColmapBackendOptions& options) {
  options.Check();
  const auto t0 = Clock::now();
  ColmapResult result;
  ColmapBackendSummary& s = result.summary;
  bool temporary = false;
  const std::filesystem::path dir = MakeWorkspaceDir(options, temporary);
  s.workspace = dir;
  struct Cleanup {
    std::filesystem::path dir;
    bool remove;
    ~Cleanup() {
      std::error_code ignored;
      if (remove) std::filesystem::remove_all(dir, ignored);
    }
  } cleanup_dir{dir, temporary && !options.keep_workspace};

  s.num_views = depth_maps.size();
  s.splatted_pixels = WriteColmapWorkspace(rig, depth_maps, dir);
  if (s.splatted_pixels == 0) {
    throw NotFound(fmt::format("COLMAP backend: no depth sample of the {} depth maps projects into "
                               "its view; is the foot in view?",
                               depth_maps.size()));
  }
  s.write_seconds = Since(t0);
  const std::string threads = std::to_string(NumThreads());
  auto t = Clock::now();
  RunCommand({options.colmap_executable, "stereo_fusion", "--workspace_path", dir.string(),
              "--workspace_format", "COLMAP", "--input_type", "geometric", "--output_path",
              (dir / "fused.ply").string(), "--StereoFusion.num_threads", threads,
              "--StereoFusion.min_num_pixels", std::to_string(options.min_num_pixels),
              "--StereoFusion.max_reproj_error", fmt::format("{}", options.max_reproj_error_px),
              "--StereoFusion.max_depth_error", fmt::format("{}", options.max_depth_error),
              "--StereoFusion.max_normal_error", fmt::format("{}", options.max_normal_error_deg)},
             dir / "stereo_fusion.log");
  s.fusion_seconds = Since(t);
  s.fused_points = PlyVertexCount(dir / "fused.ply");
  if (s.fused_points == 0) {
    throw NotFound(fmt::format("colmap stereo_fusion fused no point from {} depth pixels (log {})",
                               s.splatted_pixels, (dir / "stereo_fusion.log").string()));
  }
  t = Clock::now();
  RunCommand({options.colmap_executable, "poisson_mesher", "--input_path",
              (dir / "fused.ply").string(), "--output_path", (dir / "meshed-poisson.ply").string(),
              "--PoissonMeshing.depth", std::to_string(options.poisson_depth),
              "--PoissonMeshing.trim", fmt::format("{}", options.poisson_trim),
              "--PoissonMeshing.num_threads", threads},
             dir / "poisson_mesher.log");
  s.poisson_seconds = Since(t);
  t = Clock::now();
  TriMesh poisson = ReadMesh(dir / "meshed-poisson.ply");
  s.poisson_faces = poisson.n_faces();
  CleanedMesh cleaned = CleanupMesh(std::move(poisson), options.cleanup);
  s.cleanup = cleaned.summary;
  result.mesh = std::move(cleaned.mesh);
  s.read_seconds = Since(t);
  s.seconds = Since(t0);
  FOOTSCAN_LOG_DEBUG("recon", "{}", s.BriefReport());
  return result;
}

}  // namespace footscan
