#include "sim/sim_scene_file.h"

#include <fmt/format.h>

#include "core/error.h"
#include "core/json_io.h"
#include "core/options.h"

namespace footscan {

std::string_view SimSceneKindName(SimSceneKind kind) {
  return kind == SimSceneKind::kFoot ? "foot" : "calibration";
}

namespace {

// Reads `key` into `value` if present (type errors name the field).
template <typename T>
void Optional(const JsonReader& reader, const char* key, T& value) {
  value = reader.GetOr<T>(key, value);
}

void ParseRig(const JsonReader& r, SimScene& scene) {
  r.ExpectOnlyKeys({"name", "cameras", "above_pods", "above_distance_m", "above_elevations_rad",
                    "above_baseline_m", "below_pods", "below_height_m", "below_baseline_m",
                    "below_span_x_m", "width", "height", "focal_px", "k1", "k2", "p1", "p2", "k3",
                    "vary_intrinsics", "frame_rate_hz", "glass_thickness_m", "glass_index",
                    "above_projectors", "below_projectors", "projector_seed"});
  RigLayoutOptions& o = scene.rig;
  Optional(r, "name", o.name);
  Optional(r, "above_pods", o.above_pods);
  Optional(r, "above_distance_m", o.above_distance_m);
  if (r.Has("above_elevations_rad")) o.above_elevations_rad = r.Numbers("above_elevations_rad");
  Optional(r, "above_baseline_m", o.above_baseline_m);
  Optional(r, "below_pods", o.below_pods);
  Optional(r, "below_height_m", o.below_height_m);
  Optional(r, "below_baseline_m", o.below_baseline_m);
  Optional(r, "below_span_x_m", o.below_span_x_m);
  const int lab_width = o.width;
  Optional(r, "width", o.width);
  Optional(r, "height", o.height);
  // A smaller sensor keeps the lab's field of view unless the focal length is given.
  if (!r.Has("focal_px")) o.focal_px *= static_cast<double>(o.width) / lab_width;
  Optional(r, "focal_px", o.focal_px);
  Optional(r, "k1", o.k1);
  Optional(r, "k2", o.k2);
  Optional(r, "p1", o.p1);
  Optional(r, "p2", o.p2);
  Optional(r, "k3", o.k3);
  Optional(r, "vary_intrinsics", o.vary_intrinsics);
  Optional(r, "frame_rate_hz", o.frame_rate_hz);
  Optional(r, "glass_thickness_m", o.glass_thickness_m);
  Optional(r, "glass_index", o.glass_index);
  Optional(r, "above_projectors", o.above_projectors);
  Optional(r, "below_projectors", o.below_projectors);
  Optional(r, "projector_seed", o.seed);
  if (r.Has("cameras")) {
    for (const JsonReader& id : r.Array("cameras")) scene.cameras.push_back(id.As<camera_id_t>());
  }
}

void ParseRender(const JsonReader& r, SimScene& scene) {
  r.ExpectOnlyKeys({"samples_per_axis", "seed", "noise", "gain_dn", "read_noise_dn",
                    "electrons_per_dn", "defocus_sigma_px", "projectors", "ambient_irradiance",
                    "exposure_s"});
  RenderOptions& o = scene.render;
  Optional(r, "samples_per_axis", o.samples_per_axis);
  Optional(r, "seed", o.seed);
  Optional(r, "noise", o.sensor.noise);
  Optional(r, "gain_dn", o.sensor.gain_dn);
  Optional(r, "read_noise_dn", o.sensor.read_noise_dn);
  Optional(r, "electrons_per_dn", o.sensor.electrons_per_dn);
  Optional(r, "defocus_sigma_px", o.sensor.defocus_sigma_px);
  Optional(r, "projectors", scene.projectors);
  Optional(r, "ambient_irradiance", scene.ambient_irradiance);
  Optional(r, "exposure_s", scene.exposure_s);
}

void ParseSubject(const JsonReader& r, SubjectOptions& o) {
  r.ExpectOnlyKeys({"side", "seed", "num_betas", "beta_sigma", "subdivision_levels", "shank",
                    "shank_top_m"});
  if (r.Has("side")) {
    const std::string side = r.Get<std::string>("side");
    if (side != "right" && side != "left") r.Fail("side", "expected \"right\" or \"left\"");
    o.side = ParseFootSide(side);
  }
  Optional(r, "seed", o.seed);
  Optional(r, "num_betas", o.num_betas);
  Optional(r, "beta_sigma", o.beta_sigma);
  Optional(r, "subdivision_levels", o.subdivision_levels);
  Optional(r, "shank", o.shank);
  Optional(r, "shank_top_m", o.shank_top_m);
}

void ParseMotion(const JsonReader& r, SimScene& scene) {
  r.ExpectOnlyKeys({"type", "seed", "start_s", "frames", "duration_s", "period_s",
                    "load_fraction"});
  MotionOptions& o = scene.motion;
  if (r.Has("type")) {
    const std::string name = r.Get<std::string>("type");
    const std::optional<MotionType> type = ParseMotionType(name);
    if (!type) {
      r.Fail("type", "expected quiet_standing, rocking, ankle_flexion, toe_curl or heel_raise");
    }
    o.type = *type;
  }
  Optional(r, "seed", o.seed);
  Optional(r, "period_s", o.period_s);
  Optional(r, "load_fraction", o.load_fraction);
  Optional(r, "start_s", scene.start_s);
  if (r.Has("frames") && r.Has("duration_s")) r.Fail("duration_s", "give frames or duration_s");
  Optional(r, "frames", scene.frames);
  if (r.Has("duration_s")) {
    const double duration = r.Get<double>("duration_s");
    if (!(duration > 0)) r.Fail("duration_s", "expected a number > 0");
    scene.frames = std::max(1, static_cast<int>(std::lround(duration * scene.rig.frame_rate_hz)));
  }
}

// Rethrows an options check of CalibSceneOptions ("CalibSceneOptions::edge_fraction = 2: must
// be in [0, 1]") as a ParseError at the JSON path of that field when the file has it.
[[noreturn]] void FailOnCheck(const JsonReader& r, const InvalidArgument& e) {
  const std::string message = e.what();
  const size_t begin = message.find("::");
  const size_t end = message.find(" = ");
  std::string field;
  if (begin != std::string::npos && end != std::string::npos && end > begin) {
    field = message.substr(begin + 2, end - begin - 2);
  }
  r.Fail(r.Has(field) ? field : "", message);
}

void ParseCalibration(const JsonReader& r, SimScene& scene) {
  r.ExpectOnlyKeys({"moving_poses", "glass_poses", "seed", "max_framesets", "min_height_m",
                    "max_height_m", "max_tilt_rad", "image_margin_px", "volume_half_x_m",
                    "volume_half_y_m", "max_attempts", "below_fraction", "below_min_gap_m",
                    "below_max_depth_m", "below_max_tilt_rad", "glass_margin_m", "edge_fraction",
                    "edge_min_distance_m", "edge_max_distance_m", "edge_min_tilt_rad",
                    "edge_max_tilt_rad", "edge_min_inset", "edge_max_inset",
                    "edge_min_visible"});
  CalibSceneOptions& o = scene.calibration;
  Optional(r, "moving_poses", o.moving_poses);
  Optional(r, "glass_poses", o.glass_poses);
  Optional(r, "seed", o.seed);
  Optional(r, "min_height_m", o.min_height_m);
  Optional(r, "max_height_m", o.max_height_m);
  Optional(r, "max_tilt_rad", o.max_tilt_rad);
  Optional(r, "image_margin_px", o.image_margin_px);
  Optional(r, "volume_half_x_m", o.volume_half_x_m);
  Optional(r, "volume_half_y_m", o.volume_half_y_m);
  Optional(r, "max_attempts", o.max_attempts);
  Optional(r, "below_fraction", o.below_fraction);
  Optional(r, "below_min_gap_m", o.below_min_gap_m);
  Optional(r, "below_max_depth_m", o.below_max_depth_m);
  Optional(r, "below_max_tilt_rad", o.below_max_tilt_rad);
  Optional(r, "glass_margin_m", o.glass_margin_m);
  Optional(r, "edge_fraction", o.edge_fraction);
  Optional(r, "edge_min_distance_m", o.edge_min_distance_m);
  Optional(r, "edge_max_distance_m", o.edge_max_distance_m);
  Optional(r, "edge_min_tilt_rad", o.edge_min_tilt_rad);
  Optional(r, "edge_max_tilt_rad", o.edge_max_tilt_rad);
  Optional(r, "edge_min_inset", o.edge_min_inset);
  Optional(r, "edge_max_inset", o.edge_max_inset);
  Optional(r, "edge_min_visible", o.edge_min_visible);
  Optional(r, "max_framesets", scene.max_framesets);
  try {
    o.Check();
  } catch (const InvalidArgument& e) {
    FailOnCheck(r, e);
  }
}

}  // namespace

void SimScene::Check() const {
  rig.Check();
  render.Check();
  OptionChecker check("SimScene");
  check.Greater("exposure_s", exposure_s, 0.0);
  check.GreaterEqual("ambient_irradiance", ambient_irradiance, 0.0);
  if (kind == SimSceneKind::kFoot) {
    subject.Check();
    check.GreaterEqual("start_s", start_s, 0.0);
    check.GreaterEqual("frames", frames, 1);
  } else {
    calibration.Check();
    check.GreaterEqual("max_framesets", max_framesets, 0);
  }
}

SimScene ParseSimScene(const nlohmann::json& doc, const std::string& file) {
  const JsonReader root(doc, file);
  root.ExpectOnlyKeys(
      {"format", "version", "kind", "name", "rig", "render", "subject", "motion", "calibration"});
  const std::string format = root.Get<std::string>("format");
  if (format != kSimSceneFormat) {
    root.Fail("format", fmt::format("expected \"{}\", got \"{}\"", kSimSceneFormat, format));
  }
  const int version = root.Get<int>("version");
  if (version != kSimSceneFormatVersion) {
    root.Fail("version", fmt::format("expected {}, got {}", kSimSceneFormatVersion, version));
  }
  SimScene scene;
  const std::string kind = root.Get<std::string>("kind");
  if (kind == "calibration") {
    scene.kind = SimSceneKind::kCalibration;
    scene.projectors = false;  // speckle off while calibrating, the room lit
    scene.ambient_irradiance = 1.0;
  } else if (kind != "foot") {
    root.Fail("kind", fmt::format("expected \"foot\" or \"calibration\", got \"{}\"", kind));
  }
  scene.name = root.GetOr<std::string>("name", std::filesystem::path(file).stem().string());
  if (root.Has("rig")) ParseRig(root.Object("rig"), scene);
  if (root.Has("render")) ParseRender(root.Object("render"), scene);
  const bool foot = scene.kind == SimSceneKind::kFoot;
  if (root.Has("subject")) {
    if (!foot) root.Fail("subject", "only for kind \"foot\"");
    ParseSubject(root.Object("subject"), scene.subject);
  }
  if (root.Has("motion")) {
    if (!foot) root.Fail("motion", "only for kind \"foot\"");
    ParseMotion(root.Object("motion"), scene);
  }
  if (root.Has("calibration")) {
    if (foot) root.Fail("calibration", "only for kind \"calibration\"");
    ParseCalibration(root.Object("calibration"), scene);
  }
  scene.motion.frame_rate_hz = scene.rig.frame_rate_hz;
  try {
    scene.Check();
  } catch (const InvalidArgument& e) {
    throw ParseError(file, "", e.what());
  }
  return scene;
}

SimScene ReadSimSceneFile(const std::filesystem::path& path) {
  return ParseSimScene(ReadJsonFile(path), path.string());
}

nlohmann::json SimScene::ToJson() const {
  const RigLayoutOptions& o = rig;
  nlohmann::json rig_json = {
      {"name", o.name}, {"above_pods", o.above_pods}, {"above_distance_m", o.above_distance_m},
      {"above_elevations_rad", o.above_elevations_rad}, {"above_baseline_m", o.above_baseline_m},
      {"below_pods", o.below_pods}, {"below_height_m", o.below_height_m},
      {"below_baseline_m", o.below_baseline_m}, {"below_span_x_m", o.below_span_x_m},
      {"width", o.width}, {"height", o.height}, {"focal_px", o.focal_px}, {"k1", o.k1},
      {"k2", o.k2}, {"p1", o.p1}, {"p2", o.p2}, {"k3", o.k3},
      {"vary_intrinsics", o.vary_intrinsics}, {"frame_rate_hz", o.frame_rate_hz},
      {"glass_thickness_m", o.glass_thickness_m}, {"glass_index", o.glass_index},
      {"above_projectors", o.above_projectors}, {"below_projectors", o.below_projectors},
      {"projector_seed", o.seed}};
  if (!cameras.empty()) rig_json["cameras"] = cameras;
  const SensorOptions& s = render.sensor;
  nlohmann::json doc = {
      {"format", std::string(kSimSceneFormat)}, {"version", kSimSceneFormatVersion},
      {"kind", std::string(SimSceneKindName(kind))}, {"name", name}, {"rig", rig_json},
      {"render", {{"samples_per_axis", render.samples_per_axis}, {"seed", render.seed},
                  {"noise", s.noise}, {"gain_dn", s.gain_dn}, {"read_noise_dn", s.read_noise_dn},
                  {"electrons_per_dn", s.electrons_per_dn},
                  {"defocus_sigma_px", s.defocus_sigma_px}, {"projectors", projectors},
                  {"ambient_irradiance", ambient_irradiance}, {"exposure_s", exposure_s}}}};
  if (kind == SimSceneKind::kFoot) {
    doc["subject"] = {{"side", FootSideName(subject.side)}, {"seed", subject.seed},
                      {"num_betas", subject.num_betas}, {"beta_sigma", subject.beta_sigma},
                      {"subdivision_levels", subject.subdivision_levels},
                      {"shank", subject.shank}, {"shank_top_m", subject.shank_top_m}};
    doc["motion"] = {{"type", std::string(MotionTypeName(motion.type))}, {"seed", motion.seed},
                     {"start_s", start_s}, {"frames", frames}, {"period_s", motion.period_s},
                     {"load_fraction", motion.load_fraction}};
  } else {
    const CalibSceneOptions& c = calibration;
    doc["calibration"] = {
        {"moving_poses", c.moving_poses}, {"glass_poses", c.glass_poses}, {"seed", c.seed},
        {"max_framesets", max_framesets}, {"min_height_m", c.min_height_m},
        {"max_height_m", c.max_height_m}, {"max_tilt_rad", c.max_tilt_rad},
        {"image_margin_px", c.image_margin_px}, {"volume_half_x_m", c.volume_half_x_m},
        {"volume_half_y_m", c.volume_half_y_m}, {"max_attempts", c.max_attempts},
        {"below_fraction", c.below_fraction}, {"below_min_gap_m", c.below_min_gap_m},
        {"below_max_depth_m", c.below_max_depth_m},
        {"below_max_tilt_rad", c.below_max_tilt_rad}, {"glass_margin_m", c.glass_margin_m},
        {"edge_fraction", c.edge_fraction}, {"edge_min_distance_m", c.edge_min_distance_m},
        {"edge_max_distance_m", c.edge_max_distance_m},
        {"edge_min_tilt_rad", c.edge_min_tilt_rad}, {"edge_max_tilt_rad", c.edge_max_tilt_rad},
        {"edge_min_inset", c.edge_min_inset}, {"edge_max_inset", c.edge_max_inset},
        {"edge_min_visible", c.edge_min_visible}};
  }
  return doc;
}

void WriteSimSceneFile(const std::filesystem::path& path, const SimScene& scene) {
  WriteJsonFileAtomic(path, scene.ToJson());
}

}  // namespace footscan
