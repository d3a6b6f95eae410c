#include "sim/ground_truth.h"

#include <fmt/format.h>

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
  return truth;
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
    const nlohmann::json frame = {
        {"frameset", f.frameset},
        {"time_s", f.time_s},
        {"mesh", stem.substr(10) + ".ply"},
        {"params", {{"pose", Vector(f.params.pose)}, {"betas", Vector(f.params.betas)},
                    {"trans", Vector(f.params.trans)}}},
        {"world_from_model",
         {{"rotation_xyzw", {f.world_from_model.rotation.x(), f.world_from_model.rotation.y(),
                             f.world_from_model.rotation.z(), f.world_from_model.rotation.w()}},
          {"translation", Vector(f.world_from_model.translation)}}},
        {"load", {{"load_fraction", f.load_fraction}, {"com_fraction", f.com_fraction}}},
        {"contact_model_vertices", ContactIds(f.model_contact)},
        {"contact_fine_vertices", ContactIds(f.fine_contact)}};
    WriteJsonFileAtomic(dir / (stem + ".json"), frame);
    index.push_back({{"frameset", f.frameset}, {"time_s", f.time_s}, {"file", stem + ".json"}});
  }
  const TruthSubject& s = truth.subject;
  WriteJsonFileAtomic(
      dir / "truth.json",
      {{"format", std::string(kTruthFormat)},
       {"version", kTruthFormatVersion},
       {"rig", "rig.json"},
       {"subject", {{"name", s.name}, {"side", s.side}, {"model", s.model},
                    {"num_model_vertices", s.num_model_vertices},
                    {"num_fine_vertices", s.num_fine_vertices},
                    {"subdivision_levels", s.subdivision_levels}}},
       {"framesets", index}});
}

namespace {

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
  const JsonReader pose = root.Object("world_from_model");
  const std::vector<double> q = pose.Numbers("rotation_xyzw", 4);
  f.world_from_model = Rigid3d(Eigen::Quaterniond(q[3], q[0], q[1], q[2]),
                               ToVector(pose.Numbers("translation", 3)));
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
  if (version != kTruthFormatVersion) {
    root.Fail("version", fmt::format("expected {}, got {}", kTruthFormatVersion, version));
  }
  GroundTruth truth;
  truth.rig = ReadRigFile(dir / root.Get<std::string>("rig"));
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
