#include "calib/rig_io.h"

#include "core/error.h"
#include "core/json_io.h"

#include <fmt/format.h>

#include <cmath>

namespace footscan {

namespace {

Eigen::Vector3d Vector3(const JsonReader& reader, const std::string& key) {
  const std::vector<double> values = reader.Numbers(key, 3);
  return Eigen::Vector3d(values[0], values[1], values[2]);
}

GlassPlate ReadPlate(const JsonReader& reader) {
  reader.ExpectOnlyKeys({"normal", "offset_m", "thickness_m", "refractive_index", "size_m"});
  GlassPlate plate;
  plate.normal = Vector3(reader, "normal");
  plate.offset_m = reader.Get<double>("offset_m");
  plate.thickness_m = reader.Get<double>("thickness_m");
  plate.refractive_index = reader.Get<double>("refractive_index");
  const std::vector<double> size = reader.Numbers("size_m", 2);
  plate.size_x_m = size[0];
  plate.size_y_m = size[1];
  return plate;
}

BrownConradyIntrinsics ReadIntrinsics(const JsonReader& reader) {
  reader.ExpectOnlyKeys({"fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2", "k3"});
  BrownConradyIntrinsics in;
  in.fx = reader.Get<double>("fx");
  in.fy = reader.Get<double>("fy");
  in.cx = reader.Get<double>("cx");
  in.cy = reader.Get<double>("cy");
  in.k1 = reader.Get<double>("k1");
  in.k2 = reader.Get<double>("k2");
  in.p1 = reader.Get<double>("p1");
  in.p2 = reader.Get<double>("p2");
  in.k3 = reader.Get<double>("k3");
  return in;
}

Rigid3d ReadPose(const JsonReader& reader) {
  reader.ExpectOnlyKeys({"rotation_xyzw", "translation_m"});
  const std::vector<double> q = reader.Numbers("rotation_xyzw", 4);
  const Eigen::Quaterniond rotation(q[3], q[0], q[1], q[2]);  // Eigen's constructor takes w first
  if (!(std::abs(rotation.norm() - 1.0) <= 1e-6)) {
    reader.Fail("rotation_xyzw", fmt::format("expected a unit quaternion [x, y, z, w] (norm 1 +- "
                                             "1e-6), got norm {}",
                                             rotation.norm()));
  }
  return Rigid3d(rotation, Vector3(reader, "translation_m"));
}

RigCamera ReadCamera(const JsonReader& reader) {
  reader.ExpectOnlyKeys(
      {"id", "name", "role", "pod", "image_size", "model", "intrinsics", "cam_from_world"});
  RigCamera camera;
  const long long id = reader.Get<long long>("id");
  if (id < 0 || id >= static_cast<long long>(kInvalidId<camera_id_t>)) {
    reader.Fail("id",
                fmt::format("expected an integer in [0, {}), got {}", kInvalidId<camera_id_t>, id));
  }
  camera.id = static_cast<camera_id_t>(id);
  camera.name = reader.Get<std::string>("name");
  const std::string role = reader.Get<std::string>("role");
  const std::optional<CameraRole> parsed_role = ParseCameraRole(role);
  if (!parsed_role)
    reader.Fail("role", fmt::format("expected \"above\" or \"below\", got \"{}\"", role));
  camera.role = *parsed_role;
  camera.pod = reader.GetOr<std::string>("pod", "");
  const std::vector<JsonReader> size = reader.Array("image_size");
  if (size.size() != 2) {
    reader.Fail("image_size",
                fmt::format("expected [width, height], got {} elements", size.size()));
  }
  camera.width = size[0].As<int>();
  camera.height = size[1].As<int>();
  camera.model = reader.Get<std::string>("model");
  camera.intrinsics = ReadIntrinsics(reader.Object("intrinsics"));
  camera.cam_from_world = ReadPose(reader.Object("cam_from_world"));
  return camera;
}

}  // namespace

Rig RigFromJson(const nlohmann::json& json, const std::string& file) {
  const JsonReader root(json, file);
  root.ExpectOnlyKeys({"format", "version", "name", "trigger", "plate", "cameras"});
  const std::string format = root.Get<std::string>("format");
  if (format != kRigFormat) {
    root.Fail("format",
              fmt::format("expected \"{}\", got \"{}\" (is this a rig file?)", kRigFormat, format));
  }
  const int version = root.Get<int>("version");
  if (version != kRigFormatVersion) {
    root.Fail("version", fmt::format("expected {}, got {}: this footscan reads rig files of "
                                     "version {}; upgrade footscan or convert the file",
                                     kRigFormatVersion, version, kRigFormatVersion));
  }
  Rig rig;
  rig.name = root.GetOr<std::string>("name", "");
  const JsonReader trigger = root.Object("trigger");
  trigger.ExpectOnlyKeys({"name", "frame_rate_hz"});
  rig.trigger.name = trigger.Get<std::string>("name");
  rig.trigger.frame_rate_hz = trigger.Get<double>("frame_rate_hz");
  if (root.Has("plate")) {
    rig.plate = ReadPlate(root.Object("plate"));
  }
  for (const JsonReader& camera : root.Array("cameras")) rig.cameras.push_back(ReadCamera(camera));
  if (const std::optional<RigProblem> problem = rig.FindProblem()) {
    throw ParseError(file, problem->field, problem->expectation);
  }
  return rig;
}

nlohmann::json RigToJson(const Rig& rig) {
  rig.Check();
  nlohmann::json json;
  json["format"] = kRigFormat;
  json["version"] = kRigFormatVersion;
  json["name"] = rig.name;
  json["trigger"] = {{"name", rig.trigger.name}, {"frame_rate_hz", rig.trigger.frame_rate_hz}};
  if (rig.plate) {
    const GlassPlate& plate = *rig.plate;
    json["plate"] = {{"normal", {plate.normal.x(), plate.normal.y(), plate.normal.z()}},
                     {"offset_m", plate.offset_m},
                     {"thickness_m", plate.thickness_m},
                     {"refractive_index", plate.refractive_index},
                     {"size_m", {plate.size_x_m, plate.size_y_m}}};
  }
  json["cameras"] = nlohmann::json::array();
  for (const RigCamera& camera : rig.cameras) {
    const BrownConradyIntrinsics& in = camera.intrinsics;
    const Eigen::Quaterniond& q = camera.cam_from_world.rotation;
    const Eigen::Vector3d& t = camera.cam_from_world.translation;
    json["cameras"].push_back({{"id", camera.id},
                               {"name", camera.name},
                               {"role", CameraRoleName(camera.role)},
                               {"pod", camera.pod},
                               {"image_size", {camera.width, camera.height}},
                               {"model", camera.model},
                               {"intrinsics",
                                {{"fx", in.fx},
                                 {"fy", in.fy},
                                 {"cx", in.cx},
                                 {"cy", in.cy},
                                 {"k1", in.k1},
                                 {"k2", in.k2},
                                 {"p1", in.p1},
                                 {"p2", in.p2},
                                 {"k3", in.k3}}},
                               {"cam_from_world",
                                {{"rotation_xyzw", {q.x(), q.y(), q.z(), q.w()}},
                                 {"translation_m", {t.x(), t.y(), t.z()}}}}});
  }
  return json;
}

Rig ReadRigFile(const std::filesystem::path& path) {
  return RigFromJson(ReadJsonFile(path), path.string());
}

void WriteRigFile(const std::filesystem::path& path, const Rig& rig) {
  WriteJsonFileAtomic(path, RigToJson(rig));
}

}  // namespace footscan
