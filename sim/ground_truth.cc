#include "sim/ground_truth.h"

#include <fmt/format.h>

#include <cmath>

#include "calib/board.h"
#include "calib/rig_io.h"
#include "core/error.h"
#include "core/json_io.h"
#include "core/mesh_io.h"

namespace footscan {

namespace {

nlohmann::json Vector(const Eigen::VectorXd& v) {
  return std::vector<double>(v.data(), v.data() + v.size());
}

std::vector<int> ContactIds(const std::vector<uint8_t>& labels) {
  std::vector<int> ids;
  for (size_t v = 0; v < labels.size(); ++v) {
    if (labels[v]) ids.push_back(static_cast<int>(v));
  }
  return ids;
}

std::vector<uint8_t> ContactLabels(const JsonReader& reader, const std::string& key, int count) {
  std::vector<uint8_t> labels(count, 0);
  for (const JsonReader& entry : reader.Array(key)) {
    const int id = entry.As<int>();
    if (id < 0 || id >= count) entry.Fail("", fmt::format("expected a vertex id in [0, {})", count));
    labels[id] = 1;
  }
  return labels;
}

Eigen::VectorXd ToVector(const std::vector<double>& values) {
  return Eigen::Map<const Eigen::VectorXd>(values.data(), static_cast<Eigen::Index>(values.size()));
}

std::string FramesetStem(frameset_id_t frameset) { return fmt::format("framesets/{:06d}", frameset); }

nlohmann::json PoseJson(const Rigid3d& pose) {
  return {{"rotation_xyzw", {pose.rotation.x(), pose.rotation.y(), pose.rotation.z(),
                             pose.rotation.w()}},
          {"translation", Vector(pose.translation)}};
}

Rigid3d ReadPose(const JsonReader& pose) {
  const std::vector<double> q = pose.Numbers("rotation_xyzw", 4);
  const Eigen::Quaterniond rotation(q[3], q[0], q[1], q[2]);
  if (std::abs(rotation.norm() - 1.0) > 1e-6) pose.Fail("rotation_xyzw", "expected a unit quaternion");
  return Rigid3d(rotation, ToVector(pose.Numbers("translation", 3)));
}

constexpr const char* kCalibrationFile = "calibration.json";
constexpr const char* kBoardsFile = "boards.json";

void WriteCalibration(const std::filesystem::path& dir, const TruthCalibration& calibration) {
  SaveBoardFile(dir / kBoardsFile, calibration.boards);
  nlohmann::json poses = nlohmann::json::array();
  for (const CalibBoardPose& p : calibration.poses) {
    poses.push_back({{"frameset", p.frameset}, {"board", p.board_id},
                     {"world_from_board", PoseJson(p.world_from_board)}, {"on_glass", p.on_glass},
                     {"aimed_at", p.aimed_at == kInvalidId<camera_id_t> ? nlohmann::json(nullptr)
                                                                        : nlohmann::json(p.aimed_at)}});
  }
  nlohmann::json sightings = nlohmann::json::array();
  for (const BoardSighting& s : calibration.sightings) {
    sightings.push_back({{"frameset", s.frameset}, {"camera", s.camera},
                         {"face", s.face == BoardFace::kFront ? "front" : "back"}});
  }
  WriteJsonFileAtomic(dir / kCalibrationFile, {{"boards", kBoardsFile}, {"poses", poses},
                                               {"sightings", sightings}});
}

TruthCalibration ReadCalibration(const std::filesystem::path& dir, const std::string& file) {
  const std::filesystem::path path = dir / file;
  const nlohmann::json doc = ReadJsonFile(path);
  const JsonReader root(doc, path.string());
  TruthCalibration calibration;
  calibration.boards = LoadBoardFile(dir / root.Get<std::string>("boards"));
  auto known_board = [&](const std::string& id) {
    for (const BoardDefinition& b : calibration.boards) {
      if (b.id == id) return true;
    }
    return false;
  };
  for (const JsonReader& entry : root.Array("poses")) {
    CalibBoardPose pose;
    pose.frameset = entry.Get<int>("frameset");
    pose.board_id = entry.Get<std::string>("board");
    if (!known_board(pose.board_id)) entry.Fail("board", "expected a board id of the board file");
    pose.world_from_board = ReadPose(entry.Object("world_from_board"));
    pose.on_glass = entry.Get<bool>("on_glass");
    pose.aimed_at = entry.GetOr<camera_id_t>("aimed_at", kInvalidId<camera_id_t>);
    calibration.poses.push_back(pose);
  }
  for (const JsonReader& entry : root.Array("sightings")) {
    BoardSighting sighting;
    sighting.frameset = entry.Get<int>("frameset");
    sighting.camera = entry.Get<camera_id_t>("camera");
    const std::string face = entry.Get<std::string>("face");
    if (face != "front" && face != "back") entry.Fail("face", "expected \"front\" or \"back\"");
    sighting.face = face == "front" ? BoardFace::kFront : BoardFace::kBack;
    calibration.sightings.push_back(sighting);
  }
  return calibration;
}

}  // namespace

TruthFrameset MakeTruthFrameset(frameset_id_t frameset, const MotionFrame& motion,
                                const FootFrame& foot, const FaceMatrix& fine_faces) {
  TruthFrameset truth;
  truth.frameset = frameset;
  truth.time_s = motion.time_s;
  truth.params = foot.params;
  truth.world_from_model = foot.world_from_model;
  truth.load_fraction = motion.load_fraction;
  truth.com_fraction = motion.com_fraction;
  truth.fine_vertices = foot.deformation.fine_vertices;
  truth.fine_faces = fine_faces;
  truth.model_contact = foot.deformation.coarse_contact;
  truth.fine_contact = foot.deformation.fine_contact;
  truth.shank_vertices = foot.shank.vertices;
  truth.shank_faces = foot.shank.faces;
  return truth;
}

void TrueSurface(const TruthFrameset& truth, VertexMatrix& vertices, FaceMatrix& faces) {
  if (truth.shank_vertices.rows() == 0) {
    vertices = truth.fine_vertices;
    faces = truth.fine_faces;
    return;
  }
  ShankMesh shank{truth.shank_vertices, truth.shank_faces};
  WeldShank(truth.fine_vertices, truth.fine_faces, SingleBoundaryLoop(truth.fine_faces), shank,
            vertices, faces);
}

TruthSubject MakeTruthSubject(const Subject& subject) {
  return {subject.name, FootSideName(subject.side), subject.model->name, subject.num_vertices(),
          subject.num_fine_vertices(), subject.subdivision->levels};
}

void WriteGroundTruth(const std::filesystem::path& dir, const GroundTruth& truth) {
  std::filesystem::create_directories(dir / "framesets");
  WriteRigFile(dir / "rig.json", truth.rig);
  nlohmann::json index = nlohmann::json::array();
  for (const TruthFrameset& f : truth.framesets) {
    const std::string stem = FramesetStem(f.frameset);
    WriteMesh(dir / (stem + ".ply"), MeshFromArrays(f.fine_vertices, f.fine_faces));
    nlohmann::json frame = {
        {"frameset", f.frameset},
        {"time_s", f.time_s},
        {"mesh", stem.substr(10) + ".ply"},
        {"params", {{"pose", Vector(f.params.pose)}, {"betas", Vector(f.params.betas)},
                    {"trans", Vector(f.params.trans)}}},
        {"world_from_model", PoseJson(f.world_from_model)},
        {"load", {{"load_fraction", f.load_fraction}, {"com_fraction", f.com_fraction}}},
        {"contact_model_vertices", ContactIds(f.model_contact)},
        {"contact_fine_vertices", ContactIds(f.fine_contact)}};
    if (f.shank_vertices.rows() > 0) {
      WriteMesh(dir / (stem + "-shank.ply"), MeshFromArrays(f.shank_vertices, f.shank_faces));
      frame["shank_mesh"] = stem.substr(10) + "-shank.ply";
    }
    WriteJsonFileAtomic(dir / (stem + ".json"), frame);
    index.push_back({{"frameset", f.frameset}, {"time_s", f.time_s}, {"file", stem + ".json"}});
  }
  nlohmann::json root = {{"format", std::string(kTruthFormat)},
                         {"version", kTruthFormatVersion},
                         {"kind", truth.kind},
                         {"rig", "rig.json"},
                         {"framesets", index}};
  if (truth.kind == "foot") {
    const TruthSubject& s = truth.subject;
    root["subject"] = {{"name", s.name}, {"side", s.side}, {"model", s.model},
                       {"num_model_vertices", s.num_model_vertices},
                       {"num_fine_vertices", s.num_fine_vertices},
                       {"subdivision_levels", s.subdivision_levels}};
  }
  if (truth.calibration) {
    WriteCalibration(dir, *truth.calibration);
    root["calibration"] = kCalibrationFile;
  }
  if (!truth.masks.empty()) root["masks"] = truth.masks;
  WriteJsonFileAtomic(dir / "truth.json", root);
}

std::filesystem::path TruthMaskPath(const std::filesystem::path& dir, const GroundTruth& truth,
                                    frameset_id_t frameset, const std::string& camera_name) {
  if (truth.masks.empty()) throw FailedPrecondition("ground truth: no masks were written");
  std::string file = truth.masks;
  const auto replace = [&](const std::string& key, const std::string& value) {
    for (size_t at = file.find(key); at != std::string::npos; at = file.find(key, at + value.size())) {
      file.replace(at, key.size(), value);
    }
  };
  replace("{frameset}", fmt::format("{:06d}", frameset));
  replace("{camera}", camera_name);
  return dir / file;
}

namespace {

// The shank of a frameset; its first vertices must lie on the fine mesh's leg-cut loop.
void ReadShank(const std::filesystem::path& path, TruthFrameset& f) {
  const TriMesh mesh = ReadMesh(path);
  f.shank_vertices = MeshVertices(mesh);
  f.shank_faces = MeshFaces(mesh);
  const std::vector<int> loop = SingleBoundaryLoop(f.fine_faces);
  bool on_loop = f.shank_vertices.rows() > static_cast<Eigen::Index>(loop.size());
  for (size_t i = 0; on_loop && i < loop.size(); ++i) {
    on_loop = (f.shank_vertices.row(static_cast<Eigen::Index>(i)) - f.fine_vertices.row(loop[i]))
                  .norm() <= 1e-6;
  }
  if (!on_loop) {
    throw ParseError(path.string(), "vertices",
                     fmt::format("expected the first {} vertices on the foot mesh's leg-cut loop "
                                 "(within 1 um), then the shank's rings", loop.size()));
  }
}

TruthFrameset ReadFrameset(const std::filesystem::path& dir, const std::string& file,
                           const TruthSubject& subject) {
  const std::filesystem::path path = dir / file;
  const nlohmann::json doc = ReadJsonFile(path);
  const JsonReader root(doc, path.string());
  TruthFrameset f;
  f.frameset = root.Get<frameset_id_t>("frameset");
  f.time_s = root.Get<double>("time_s");
  const JsonReader params = root.Object("params");
  f.params.pose = ToVector(params.Numbers("pose"));
  f.params.betas = ToVector(params.Numbers("betas"));
  f.params.trans = ToVector(params.Numbers("trans", 3));
  f.world_from_model = ReadPose(root.Object("world_from_model"));
  const JsonReader load = root.Object("load");
  f.load_fraction = load.Get<double>("load_fraction");
  f.com_fraction = load.Get<double>("com_fraction");
  f.model_contact = ContactLabels(root, "contact_model_vertices", subject.num_model_vertices);
  f.fine_contact = ContactLabels(root, "contact_fine_vertices", subject.num_fine_vertices);
  const std::filesystem::path mesh_path = path.parent_path() / root.Get<std::string>("mesh");
  const TriMesh mesh = ReadMesh(mesh_path);
  f.fine_vertices = MeshVertices(mesh);
  f.fine_faces = MeshFaces(mesh);
  if (f.fine_vertices.rows() != subject.num_fine_vertices) {
    throw ParseError(mesh_path.string(), "vertices",
                     fmt::format("expected {} vertices (truth.json /subject/num_fine_vertices), "
                                 "got {}", subject.num_fine_vertices, f.fine_vertices.rows()));
  }
  if (root.Has("shank_mesh")) ReadShank(path.parent_path() / root.Get<std::string>("shank_mesh"), f);
  return f;
}

}  // namespace

GroundTruth ReadGroundTruth(const std::filesystem::path& dir) {
  const std::filesystem::path path = dir / "truth.json";
  const nlohmann::json doc = ReadJsonFile(path);
  const JsonReader root(doc, path.string());
  const std::string format = root.Get<std::string>("format");
  if (format != kTruthFormat) {
    root.Fail("format", fmt::format("expected \"{}\", got \"{}\"", kTruthFormat, format));
  }
  const int version = root.Get<int>("version");
  if (version < 1 || version > kTruthFormatVersion) {
    root.Fail("version", fmt::format("expected 1 to {}, got {}", kTruthFormatVersion, version));
  }
  GroundTruth truth;
  if (version >= 2) {
    truth.kind = root.Get<std::string>("kind");
    if (truth.kind != "foot" && truth.kind != "calibration") {
      root.Fail("kind", "expected \"foot\" or \"calibration\"");
    }
    truth.masks = root.GetOr<std::string>("masks", "");
    if (root.Has("calibration")) {
      truth.calibration = ReadCalibration(dir, root.Get<std::string>("calibration"));
    } else if (truth.kind == "calibration") {
      root.Fail("calibration", "missing (required for kind \"calibration\")");
    }
  }
  truth.rig = ReadRigFile(dir / root.Get<std::string>("rig"));
  if (truth.kind != "foot") return truth;
  const JsonReader subject = root.Object("subject");
  truth.subject = {subject.Get<std::string>("name"), subject.Get<std::string>("side"),
                   subject.Get<std::string>("model"), subject.Get<int>("num_model_vertices"),
                   subject.Get<int>("num_fine_vertices"), subject.Get<int>("subdivision_levels")};
  for (const JsonReader& entry : root.Array("framesets")) {
    truth.framesets.push_back(ReadFrameset(dir, entry.Get<std::string>("file"), truth.subject));
  }
  return truth;
}

}  // namespace footscan
