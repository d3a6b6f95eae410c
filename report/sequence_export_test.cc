#include "report/sequence_export.h"

#include <gtest/gtest.h>

#include <sstream>

#include "core/error.h"
#include "core/file_util.h"
#include "report/report_test_util.h"
#include "report/tinygltf.h"

namespace footscan {
namespace {

namespace fs = std::filesystem;

const testing::TinySession& Tiny() {
  static const testing::TinySession session = testing::MakeTinySession(testing::TestDir("sequence_export_test"));
  return session;
}

// Reads accessor `index` of a loaded glTF as floats (tightly packed, as the exporter writes).
std::vector<float> Floats(const tinygltf::Model& model, int index) {
  const tinygltf::Accessor& accessor = model.accessors.at(static_cast<size_t>(index));
  EXPECT_EQ(accessor.componentType, TINYGLTF_COMPONENT_TYPE_FLOAT);
  const tinygltf::BufferView& view = model.bufferViews.at(static_cast<size_t>(accessor.bufferView));
  const size_t components = static_cast<size_t>(tinygltf::GetNumComponentsInType(static_cast<uint32_t>(accessor.type)));
  std::vector<float> values(accessor.count * components);
  const unsigned char* data = model.buffers.at(static_cast<size_t>(view.buffer)).data.data() + view.byteOffset +
                              accessor.byteOffset;
  std::memcpy(values.data(), data, values.size() * sizeof(float));
  return values;
}

tinygltf::Model Load(const fs::path& file) {
  tinygltf::TinyGLTF loader;
  tinygltf::Model model;
  std::string error, warning;
  const bool ok = file.extension() == ".glb"
                      ? loader.LoadBinaryFromFile(&model, &error, &warning, file.string())
                      : loader.LoadASCIIFromFile(&model, &error, &warning, file.string());
  EXPECT_TRUE(ok) << error;
  EXPECT_TRUE(warning.empty()) << warning;
  return model;
}

// Loads the glTF back and checks it against the fit: counts, bounds, frame k's morphed
// positions = the fitted surface of frame k (1e-6 m), the animation keys = the frame times.
void CheckGltf(const fs::path& file, const testing::TinySession& tiny, FitMeshKind kind) {
  const tinygltf::Model model = Load(file);
  const FitRun fit = ReadFitRun(tiny.fit);
  ASSERT_EQ(model.meshes.size(), 1u);
  ASSERT_EQ(model.meshes[0].primitives.size(), 1u);
  const tinygltf::Primitive& primitive = model.meshes[0].primitives[0];
  const TriMesh first = ReadFitMesh(fit, 0, kind);
  const size_t num_vertices = first.n_vertices();
  const tinygltf::Accessor& position = model.accessors.at(static_cast<size_t>(primitive.attributes.at("POSITION")));
  EXPECT_EQ(position.count, num_vertices);
  EXPECT_EQ(model.accessors.at(static_cast<size_t>(primitive.indices)).count, 3 * first.n_faces());
  const std::vector<float> base = Floats(model, primitive.attributes.at("POSITION"));
  ASSERT_EQ(position.minValues.size(), 3u);
  for (size_t c = 0; c < 3; ++c) {
    float lo = base[c], hi = base[c];
    for (size_t v = 0; v < num_vertices; ++v) lo = std::min(lo, base[v * 3 + c]), hi = std::max(hi, base[v * 3 + c]);
    EXPECT_EQ(position.minValues[c], lo);
    EXPECT_EQ(position.maxValues[c], hi);
  }
  ASSERT_EQ(primitive.targets.size(), fit.records.size());
  for (size_t k = 0; k < fit.records.size(); ++k) {
    const std::vector<float> delta = Floats(model, primitive.targets[k].at("POSITION"));
    const VertexMatrix expected = MeshVertices(ReadFitMesh(fit, fit.records[k].frameset, kind));
    double worst = 0.0;
    for (size_t v = 0; v < num_vertices; ++v) {
      for (size_t c = 0; c < 3; ++c) {
        const double morphed = static_cast<double>(base[v * 3 + c]) + static_cast<double>(delta[v * 3 + c]);
        worst = std::max(worst, std::abs(morphed - expected(static_cast<Eigen::Index>(v), static_cast<Eigen::Index>(c))));
      }
    }
    EXPECT_LT(worst, 1e-6) << "frame " << k;
  }
  ASSERT_EQ(model.animations.size(), 1u);
  const tinygltf::Animation& animation = model.animations[0];
  ASSERT_EQ(animation.channels.size(), 1u);
  EXPECT_EQ(animation.channels[0].target_path, "weights");
  EXPECT_EQ(model.nodes.at(static_cast<size_t>(animation.channels[0].target_node)).mesh, 0);
  const tinygltf::AnimationSampler& sampler = animation.samplers.at(0);
  const std::vector<float> keys = Floats(model, sampler.input);
  ASSERT_EQ(keys.size(), tiny.times_s.size());
  for (size_t k = 0; k < keys.size(); ++k) EXPECT_EQ(keys[k], static_cast<float>(tiny.times_s[k]));
  const std::vector<float> weights = Floats(model, sampler.output);
  ASSERT_EQ(weights.size(), keys.size() * keys.size());
  for (size_t k = 0; k < keys.size(); ++k) {
    for (size_t j = 0; j < keys.size(); ++j) EXPECT_EQ(weights[k * keys.size() + j], k == j ? 1.0f : 0.0f);
  }
  // The root node turns footscan's +z up into glTF's +y up.
  const tinygltf::Node& root = model.nodes.at(static_cast<size_t>(model.scenes.at(0).nodes.at(0)));
  ASSERT_EQ(root.rotation.size(), 4u);
  EXPECT_NEAR(root.rotation[0], -std::sqrt(0.5), 1e-12);
  EXPECT_NEAR(root.rotation[3], std::sqrt(0.5), 1e-12);
  EXPECT_EQ(model.scenes[0].extras.Get("format").Get<std::string>(), std::string(kGltfExtrasFormat));
  EXPECT_EQ(model.scenes[0].extras.Get("framesets").ArrayLen(), fit.records.size());
}

TEST(GltfExport, BinaryAndJsonFilesLoadBackWithEveryFrameAsAMorphTarget) {
  const testing::TinySession& tiny = Tiny();
  const FitRun fit = ReadFitRun(tiny.fit);
  const ReconRun recon = ReadReconRun(tiny.recon);
  const std::vector<double> times = FitFrameTimes(fit, &recon, 60.0);
  EXPECT_EQ(times, tiny.times_s);
  const fs::path out = tiny.dir / "gltf";
  fs::create_directories(out);
  const GltfExportSummary glb = WriteFitGltf(out / "fit.glb", fit, times);
  EXPECT_EQ(glb.num_frames, 3);
  EXPECT_EQ(glb.num_vertices, 4151);  // 2 Loop levels of the 266-vertex model
  CheckGltf(out / "fit.glb", tiny, FitMeshKind::kSurface);
  GltfExportOptions model_mesh;
  model_mesh.mesh = FitMeshKind::kModel;
  const GltfExportSummary gltf = WriteFitGltf(out / "fit.gltf", fit, times, model_mesh);
  EXPECT_EQ(gltf.num_vertices, 266);
  CheckGltf(out / "fit.gltf", tiny, FitMeshKind::kModel);
}

TEST(GltfExport, BadRequestsAreRefused) {
  const testing::TinySession& tiny = Tiny();
  FitRun fit = ReadFitRun(tiny.fit);
  const fs::path out = tiny.dir / "gltf-bad";
  EXPECT_THROW(WriteFitGltf(out / "fit.obj", fit, tiny.times_s), InvalidArgument);
  EXPECT_THROW(WriteFitGltf(out / "fit.glb", fit, {0.0, 0.1}), InvalidArgument);      // count
  EXPECT_THROW(WriteFitGltf(out / "fit.glb", fit, {0.0, 0.2, 0.1}), InvalidArgument); // order
  // A failed frame is left out of the animation and named in the summary.
  fit.records[1].ok = false;
  fs::create_directories(out);
  const GltfExportSummary summary = WriteFitGltf(out / "fit.glb", fit, tiny.times_s);
  EXPECT_EQ(summary.num_frames, 2);
  EXPECT_EQ(summary.left_out, (std::vector<frameset_id_t>{1}));
  EXPECT_EQ(summary.times_s, (std::vector<double>{tiny.times_s[0], tiny.times_s[2]}));
  for (auto& record : fit.records) record.ok = false;
  EXPECT_THROW(WriteFitGltf(out / "fit.glb", fit, tiny.times_s), InvalidArgument);
}

std::vector<std::string> SplitCsv(const std::string& line) {
  std::vector<std::string> cells;
  std::stringstream stream(line);
  for (std::string cell; std::getline(stream, cell, ',');) cells.push_back(cell);
  if (!line.empty() && line.back() == ',') cells.emplace_back();
  return cells;
}

TEST(SequenceExport, PlyObjAndCsvOfEveryFrameReadBack) {
  const testing::TinySession& tiny = Tiny();
  const FitRun fit = ReadFitRun(tiny.fit);
  const ReconRun recon = ReadReconRun(tiny.recon);
  SequenceExportOptions options;
  options.formats = {ExportFormat::kPly, ExportFormat::kObj, ExportFormat::kCsv, ExportFormat::kGltf};
  const fs::path out = tiny.dir / "export";
  fs::remove_all(out);
  const SequenceExportSummary summary = ExportSequence(fit, &recon, options, out);
  std::cout << summary.BriefReport();
  EXPECT_EQ(summary.num_exported_frames, 3);
  EXPECT_EQ(summary.num_scans, 3);
  EXPECT_EQ(summary.files.size(), 2u * 3u * 3u + 2u);  // ply + obj x (fit, surface, scan) x 3, csv, glb
  for (const std::string& file : summary.files) EXPECT_TRUE(fs::exists(out / file)) << file;
  for (const char* extension : {".ply", ".obj"}) {
    const VertexMatrix exported = MeshVertices(ReadMesh(out / "frames" / (std::string("000001-fit-surface") + extension)));
    const VertexMatrix fitted = MeshVertices(ReadFitMesh(fit, 1, FitMeshKind::kSurface));
    ASSERT_EQ(exported.rows(), fitted.rows());
    EXPECT_LT((exported - fitted).cwiseAbs().maxCoeff(), 1e-6) << extension;  // OBJ prints 6+ digits
    EXPECT_EQ(ReadMesh(out / "frames" / (std::string("000002-scan") + extension)).n_faces(),
              ReadMesh(recon.dir / "frames" / "000002.ply").n_faces());
  }
  // The CSV: the documented header, one row per frame, values that parse back exactly.
  std::stringstream csv(ReadFileToString(out / "fit.csv"));
  std::string line;
  std::getline(csv, line);
  const std::vector<std::string> header = SplitCsv(line);
  EXPECT_EQ(header, FitCsvHeader(fit));
  const size_t num_pose = static_cast<size_t>(fit.records[0].params.pose.size());
  const size_t num_betas = static_cast<size_t>(fit.records[0].params.betas.size());
  EXPECT_EQ(header.size(), 14u + 8u + 6u + num_pose + num_betas + 1u);
  const auto column = [&](const std::string& name) {
    return static_cast<size_t>(std::find(header.begin(), header.end(), name) - header.begin());
  };
  for (size_t k = 0; k < 3; ++k) {
    ASSERT_TRUE(std::getline(csv, line));
    const std::vector<std::string> row = SplitCsv(line);
    ASSERT_EQ(row.size(), header.size()) << line;
    const FrameFitRecord& record = fit.records[k];
    EXPECT_EQ(row[column("frameset")], std::to_string(k));
    EXPECT_EQ(std::stod(row[column("time_s")]), tiny.times_s[k]);
    EXPECT_EQ(row[column("status")], "ok");
    EXPECT_EQ(std::stod(row[column("foot_length_m")]), record.measurements->foot_length_m);
    EXPECT_EQ(std::stod(row[column("scan_to_model_rms_m")]), record.residuals.scan_to_model_rms_m);
    EXPECT_EQ(std::stod(row[column("translation_z")]), record.params.translation.z());
    EXPECT_EQ(std::stod(row[column("pose_5")]), record.params.pose(5));
    EXPECT_EQ(std::stod(row[column("beta_0")]), record.params.betas(0));
  }
  EXPECT_FALSE(std::getline(csv, line));
  EXPECT_THROW(ParseExportFormat("fbx"), InvalidArgument);
}

}  // namespace
}  // namespace footscan
