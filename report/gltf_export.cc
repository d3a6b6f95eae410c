#include "report/gltf_export.h"

#include <fmt/format.h>

#include <cmath>
#include <cstring>
#include <sstream>

#include "core/error.h"
#include "core/file_util.h"
#include "core/mesh.h"
#include "report/tinygltf.h"

namespace footscan {

namespace fs = std::filesystem;

void GltfExportOptions::Check() const {
  if (mesh == FitMeshKind::kLinearSurface) {
    throw InvalidArgument("GltfExportOptions::mesh: must be the model mesh or the fitted surface");
  }
  if (name.empty()) throw InvalidArgument("GltfExportOptions::name: must not be empty");
}

nlohmann::json GltfExportSummary::ToJson() const {
  return {{"file", file.string()}, {"num_frames", num_frames}, {"num_vertices", num_vertices},
          {"num_triangles", num_triangles}, {"framesets", framesets}, {"times_s", times_s},
          {"left_out", left_out}, {"bytes", bytes}};
}

namespace {

tinygltf::Value ToValue(const nlohmann::json& json) {
  if (json.is_object()) {
    tinygltf::Value::Object object;
    for (const auto& [key, value] : json.items()) object[key] = ToValue(value);
    return tinygltf::Value(std::move(object));
  }
  if (json.is_array()) {
    tinygltf::Value::Array array;
    for (const auto& value : json) array.push_back(ToValue(value));
    return tinygltf::Value(std::move(array));
  }
  if (json.is_boolean()) return tinygltf::Value(json.get<bool>());
  if (json.is_number_integer() && std::abs(json.get<int64_t>()) < (int64_t{1} << 31)) {
    return tinygltf::Value(json.get<int>());
  }
  if (json.is_number()) return tinygltf::Value(json.get<double>());
  if (json.is_string()) return tinygltf::Value(json.get<std::string>());
  return tinygltf::Value();
}

// Appends `bytes` to buffer 0 (4-byte aligned) as a new buffer view; returns its index.
int AddView(tinygltf::Model& model, const void* bytes, size_t size, int target) {
  std::vector<unsigned char>& data = model.buffers[0].data;
  data.resize((data.size() + 3) / 4 * 4, 0);
  tinygltf::BufferView view;
  view.buffer = 0;
  view.byteOffset = data.size();
  view.byteLength = size;
  view.target = target;
  data.insert(data.end(), static_cast<const unsigned char*>(bytes), static_cast<const unsigned char*>(bytes) + size);
  model.bufferViews.push_back(view);
  return static_cast<int>(model.bufferViews.size()) - 1;
}

// A float accessor of `count` elements of `components` floats, with min/max (which glTF
// requires for POSITION and animation inputs).
int AddFloatAccessor(tinygltf::Model& model, const std::vector<float>& values, int components, int type,
                     int target, bool bounds) {
  tinygltf::Accessor accessor;
  accessor.bufferView = AddView(model, values.data(), values.size() * sizeof(float), target);
  accessor.componentType = TINYGLTF_COMPONENT_TYPE_FLOAT;
  accessor.count = values.size() / static_cast<size_t>(components);
  accessor.type = type;
  if (bounds) {
    accessor.minValues.assign(static_cast<size_t>(components), std::numeric_limits<double>::infinity());
    accessor.maxValues.assign(static_cast<size_t>(components), -std::numeric_limits<double>::infinity());
    for (size_t i = 0; i < values.size(); ++i) {
      const size_t c = i % static_cast<size_t>(components);
      accessor.minValues[c] = std::min<double>(accessor.minValues[c], values[i]);
      accessor.maxValues[c] = std::max<double>(accessor.maxValues[c], values[i]);
    }
  }
  model.accessors.push_back(accessor);
  return static_cast<int>(model.accessors.size()) - 1;
}

struct Frames {
  std::vector<VertexMatrix> vertices;
  FaceMatrix faces;
  std::vector<frameset_id_t> framesets;
  std::vector<double> times;
  std::vector<frameset_id_t> left_out;
};

Frames LoadFrames(const FitRun& fit, const std::vector<double>& times_s, FitMeshKind kind) {
  if (times_s.size() != fit.records.size()) {
    throw InvalidArgument(fmt::format("WriteFitGltf: {} times for {} fit records", times_s.size(), fit.records.size()));
  }
  Frames frames;
  for (size_t i = 0; i < fit.records.size(); ++i) {
    const FrameFitRecord& record = fit.records[i];
    if (!record.ok) {
      frames.left_out.push_back(record.frameset);
      continue;
    }
    const TriMesh mesh = ReadFitMesh(fit, record.frameset, kind);
    const FaceMatrix faces = MeshFaces(mesh);
    if (frames.vertices.empty()) {
      frames.faces = faces;
    } else if (faces != frames.faces || mesh.n_vertices() != static_cast<size_t>(frames.vertices[0].rows())) {
      throw InvalidArgument(fmt::format("{}: the mesh's vertices or faces differ from the first frame's; a "
                                        "morph-target sequence needs one topology",
                                        FitMeshPath(fit, record.frameset, kind).string()));
    }
    if (!frames.times.empty() && !(times_s[i] > frames.times.back())) {
      throw InvalidArgument(fmt::format("WriteFitGltf: frameset {} at {} s is not after the previous frame "
                                        "({} s): the animation's times must increase",
                                        record.frameset, times_s[i], frames.times.back()));
    }
    frames.vertices.push_back(MeshVertices(mesh));
    frames.framesets.push_back(record.frameset);
    frames.times.push_back(times_s[i]);
  }
  if (frames.vertices.empty()) throw InvalidArgument("WriteFitGltf: the fit has no fitted (ok) frame");
  return frames;
}

tinygltf::Model BuildModel(const Frames& frames, const FitRun& fit, const GltfExportOptions& options) {
  tinygltf::Model model;
  model.asset.version = "2.0";
  model.asset.generator = "footscan export";
  model.buffers.resize(1);
  const VertexMatrix& base = frames.vertices[0];
  const Eigen::Index num_vertices = base.rows();

  std::vector<float> positions(static_cast<size_t>(num_vertices) * 3);
  for (Eigen::Index v = 0; v < num_vertices; ++v) {
    for (int c = 0; c < 3; ++c) positions[static_cast<size_t>(v * 3 + c)] = static_cast<float>(base(v, c));
  }
  tinygltf::Primitive primitive;
  primitive.mode = TINYGLTF_MODE_TRIANGLES;
  primitive.attributes["POSITION"] =
      AddFloatAccessor(model, positions, 3, TINYGLTF_TYPE_VEC3, TINYGLTF_TARGET_ARRAY_BUFFER, true);
  std::vector<uint32_t> indices(static_cast<size_t>(frames.faces.size()));
  for (Eigen::Index f = 0; f < frames.faces.rows(); ++f) {
    for (int k = 0; k < 3; ++k) indices[static_cast<size_t>(f * 3 + k)] = static_cast<uint32_t>(frames.faces(f, k));
  }
  tinygltf::Accessor index_accessor;
  index_accessor.bufferView = AddView(model, indices.data(), indices.size() * sizeof(uint32_t),
                                      TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER);
  index_accessor.componentType = TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT;
  index_accessor.count = indices.size();
  index_accessor.type = TINYGLTF_TYPE_SCALAR;
  model.accessors.push_back(index_accessor);
  primitive.indices = static_cast<int>(model.accessors.size()) - 1;

  // One morph target per frame: the position deltas from the base (frame 0's target is zero).
  tinygltf::Value::Array target_names;
  for (size_t k = 0; k < frames.vertices.size(); ++k) {
    std::vector<float> delta(positions.size());
    for (Eigen::Index v = 0; v < num_vertices; ++v) {
      for (int c = 0; c < 3; ++c) {
        const double target = frames.vertices[k](v, c);
        delta[static_cast<size_t>(v * 3 + c)] = static_cast<float>(target - positions[static_cast<size_t>(v * 3 + c)]);
      }
    }
    primitive.targets.push_back(
        {{"POSITION", AddFloatAccessor(model, delta, 3, TINYGLTF_TYPE_VEC3, TINYGLTF_TARGET_ARRAY_BUFFER, true)}});
    target_names.push_back(tinygltf::Value(fmt::format("frameset {:06d}", frames.framesets[k])));
  }
  tinygltf::Material material;
  material.name = "skin";
  material.doubleSided = true;
  material.pbrMetallicRoughness.baseColorFactor = {0.85, 0.72, 0.62, 1.0};
  material.pbrMetallicRoughness.metallicFactor = 0.0;
  material.pbrMetallicRoughness.roughnessFactor = 0.8;
  model.materials.push_back(material);
  primitive.material = 0;

  tinygltf::Mesh mesh;
  mesh.name = options.name;
  mesh.primitives.push_back(primitive);
  mesh.weights.assign(frames.vertices.size(), 0.0);
  tinygltf::Value::Object mesh_extras;
  mesh_extras["targetNames"] = tinygltf::Value(std::move(target_names));  // three.js reads these
  mesh.extras = tinygltf::Value(std::move(mesh_extras));
  model.meshes.push_back(mesh);

  tinygltf::Node root, foot;
  root.name = "world (footscan, z up)";
  root.rotation = {-std::sqrt(0.5), 0.0, 0.0, std::sqrt(0.5)};  // -90 deg about x: z up -> y up
  root.children = {1};
  foot.name = options.name;
  foot.mesh = 0;
  model.nodes = {root, foot};
  tinygltf::Scene scene;
  scene.name = "fitted sequence";
  scene.nodes = {0};
  scene.extras = ToValue({{"format", kGltfExtrasFormat}, {"version", kGltfExtrasVersion},
                          {"framesets", frames.framesets}, {"times_s", frames.times},
                          {"side", fit.summary.value("side", "")}, {"model", fit.summary.value("model", "")},
                          {"mesh", options.mesh == FitMeshKind::kModel ? "model" : "surface"},
                          {"units", "metres"}, {"up", "+z in the mesh, +y after the root node"}});
  model.scenes.push_back(scene);
  model.defaultScene = 0;

  // The weights animation: at t_k the weights are e_k (N x N values, frame-major).
  std::vector<float> keys(frames.times.begin(), frames.times.end());
  std::vector<float> weights(frames.times.size() * frames.times.size(), 0.0f);
  for (size_t k = 0; k < frames.times.size(); ++k) weights[k * frames.times.size() + k] = 1.0f;
  tinygltf::AnimationSampler sampler;
  sampler.input = AddFloatAccessor(model, keys, 1, TINYGLTF_TYPE_SCALAR, 0, true);
  sampler.output = AddFloatAccessor(model, weights, 1, TINYGLTF_TYPE_SCALAR, 0, false);
  sampler.interpolation = "LINEAR";
  tinygltf::AnimationChannel channel;
  channel.sampler = 0;
  channel.target_node = 1;
  channel.target_path = "weights";
  tinygltf::Animation animation;
  animation.name = "frames";
  animation.samplers.push_back(sampler);
  animation.channels.push_back(channel);
  model.animations.push_back(animation);
  return model;
}

}  // namespace

GltfExportSummary WriteFitGltf(const fs::path& file, const FitRun& fit, const std::vector<double>& times_s,
                               const GltfExportOptions& options) {
  options.Check();
  const std::string extension = file.extension().string();
  if (extension != ".glb" && extension != ".gltf") {
    throw InvalidArgument(fmt::format("{}: a glTF file name must end in .glb (binary) or .gltf (JSON)", file.string()));
  }
  const Frames frames = LoadFrames(fit, times_s, options.mesh);
  const tinygltf::Model model = BuildModel(frames, fit, options);
  std::ostringstream stream;
  tinygltf::TinyGLTF writer;
  if (!writer.WriteGltfSceneToStream(&model, stream, /*prettyPrint=*/extension == ".gltf",
                                     /*writeBinary=*/extension == ".glb")) {
    throw IoError(fmt::format("{}: tinygltf could not serialise the model", file.string()));
  }
  const std::string bytes = stream.str();
  WriteFileAtomic(file, bytes);

  GltfExportSummary summary;
  summary.file = file;
  summary.num_frames = static_cast<int>(frames.vertices.size());
  summary.num_vertices = static_cast<int>(frames.vertices[0].rows());
  summary.num_triangles = static_cast<int>(frames.faces.rows());
  summary.framesets = frames.framesets;
  summary.times_s = frames.times;
  summary.left_out = frames.left_out;
  summary.bytes = bytes.size();
  return summary;
}

}  // namespace footscan
