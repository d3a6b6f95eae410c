// Writes the seed corpora of the fuzz targets (fuzz/corpus/<target>/) with the project's own
// writers, so the seeds follow the formats as they evolve:
//   build/fuzz/fuzz/make_fuzz_seeds fuzz/corpus
// Seeds are small (a few KiB; segment files 16 KiB) so the fuzzers mutate them quickly.
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include "calib/board.h"
#include "calib/example_rigs.h"
#include "calib/rig_io.h"
#include "capture/capture_config.h"
#include "core/file_util.h"
#include "core/json_io.h"
#include "core/mesh_io.h"
#include "drivers/usb_trigger/protocol.h"
#include "fitting/npz.h"
#include "fitting/supr_io.h"
#include "fuzz/deformer_seeds.h"
#include "fuzz/fuzz_util.h"
#include "fuzz/session_template.h"

using namespace footscan;
namespace fs = std::filesystem;

namespace {
fs::path root;

void Put(const std::string& target, const std::string& name, std::span<const uint8_t> bytes) {
  fs::create_directories(root / target);
  fuzz::WriteBytes(root / target / name, bytes);
}
void PutText(const std::string& target, const std::string& name, const std::string& text) {
  Put(target, name, std::span(reinterpret_cast<const uint8_t*>(text.data()), text.size()));
}
void PutFile(const std::string& target, const std::string& name, const fs::path& file) {
  PutText(target, name, ReadFileToString(file));
}

void SessionSeeds() {
  const fs::path session = fuzz::ScratchDir() / "session";
  if (!fuzz::WriteTemplateSession(session).ok()) throw Error("cannot write the template session");
  for (const auto& entry : fs::directory_iterator(session / "segments")) {
    PutFile("segment_fuzz", entry.path().filename().string(), entry.path());
  }
  PutFile("session_index_fuzz", "index.fsidx", session / kIndexFile);
  PutFile("session_json_fuzz", "manifest.json", session / kManifestFile);
  PutFile("session_json_fuzz", "session.json", session / kSessionFile);
  PutFile("json_fuzz", "manifest.json", session / kManifestFile);
  const RecordHeaderBytes header = EncodeRecordHeader(fuzz::TemplateFrameMeta(1, 2));
  Put("frame_record_fuzz", "record_header", header);
  std::vector<uint8_t> segment_header(kSegmentHeaderSize);
  EncodeSegmentHeader({3, 1, 1'700'000'000'000'000'000, "under_heel_left"}, segment_header.data());
  Put("frame_record_fuzz", "segment_header", segment_header);
}

void CaptureConfigSeeds() {
  const std::string text = R"({"version": 1, "output": "session", "rig": "rig.json",
  "frame_rate_hz": 60, "duration_s": 2.5, "frame_count": 100,
  "trigger": {"uri": "software:", "pulse_width_s": 0.0001},
  "cameras": [
    {"name": "cam0", "uri": "sim:cam0", "role": "above", "id": 0, "pixel_format": "Mono8",
     "roi": [0, 0, 640, 480], "exposure_s": 0.002, "gain_db": 1.5, "buffer_count": 8,
     "trigger_line": "Line1", "packet_size_bytes": 8192},
    {"name": "cam1", "uri": "aravis:Fake_1", "role": "below", "id": 1, "pixel_format": "Mono16",
     "exposure_s": 0.004}],
  "grouping": {"mode": "timestamp", "tolerance_s": 0.001},
  "writer": {"queue_frames": 32, "direct_io": false, "segment_max_bytes": 1073741824,
             "preallocate_bytes": 0, "sync_interval_s": 0.25, "reserve_bytes": 65536}})";
  PutText("capture_config_fuzz", "full.json", text);
  Expected<CaptureConfig> config =
      ParseCaptureConfig(nlohmann::json::parse(text), "capture.json", fuzz::ScratchDir());
  if (!config) throw Error("seed capture config: " + config.status().ToString());
  PutText("capture_config_fuzz", "written.json", config->ToJson().dump(1));
  PutText("capture_config_fuzz", "minimal.json",
          R"({"version": 1, "output": "s", "cameras": [{"name": "c", "uri": "sim:c"}]})");
}

void RigAndBoardSeeds() {
  const fs::path source = FOOTSCAN_SOURCE_DIR;
  PutFile("rig_fuzz", "lab.json", source / "tests/data/rigs/lab.json");
  Rig rig = MakeExampleLabRig();
  rig.cameras.resize(2);
  PutText("rig_fuzz", "two_cameras.json", RigToJson(rig).dump(1));
  PutText("json_fuzz", "rig.json", RigToJson(rig).dump(1));

  BoardDefinition charuco;
  charuco.id = "charuco-9x7-30mm";
  BoardDefinition double_sided = charuco;
  double_sided.id = "charuco-5x4-double";
  double_sided.squares_x = 5;
  double_sided.squares_y = 4;
  double_sided.double_sided = DoubleSidedOptions{};
  BoardDefinition chess;
  chess.id = "chess-6x5";
  chess.type = BoardType::kChessboard;
  chess.squares_x = 6;
  chess.squares_y = 5;
  const fs::path boards = fuzz::ScratchDir() / "boards.json";
  SaveBoardFile(boards, {charuco, double_sided, chess});
  PutFile("board_fuzz", "boards.json", boards);
  PutFile("json_fuzz", "boards.json", boards);
}

// A small valid SUPR-format model: a tetrahedron, 2 joints, 2 shape coefficients.
SuprModel TinyModel() {
  SuprModel m;
  m.name = "tiny";
  m.v_template.resize(4, 3);
  m.v_template << 0, 0, 0, 0.1, 0, 0, 0, 0.1, 0, 0, 0, 0.1;
  m.shapedirs = Eigen::MatrixXd::Constant(12, 2, 0.001);
  m.posedirs = Eigen::MatrixXd::Constant(12, 8, 0.0005);
  m.weights.resize(4, 2);
  m.weights << 1, 0, 0.5, 0.5, 0.25, 0.75, 0, 1;
  m.parents = {-1, 0};
  m.j_regressor = Eigen::MatrixXd::Zero(6, 13);
  for (int a = 0; a < 3; ++a) {
    m.j_regressor(a, a) = 1.0;       // joint 0 at vertex 0
    m.j_regressor(3 + a, 3 + a) = 1.0;  // joint 1 at vertex 1
  }
  m.faces.resize(4, 3);
  m.faces << 0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3;
  m.joint_names = {"root", "toe"};
  return m;
}

void ModelSeeds() {
  const std::vector<double> values = {1.5, -2, 0, 3.25, 1e-9, 7};
  const std::vector<int32_t> ints = {0, 1, -1, 2147483647};
  Put("npy_fuzz", "f8_2x3.npy", SerializeNpy(NpyArray::FromDoubles({2, 3}, values)));
  Put("npy_fuzz", "i4_4.npy", SerializeNpy(NpyArray::FromInt32s({4}, ints)));
  const std::vector<uint8_t> raw = {1, 0, 1};
  Put("npy_fuzz", "u1_3.npy", SerializeNpy(NpyArray::FromBytes(raw)));
  // Hand-written headers the writer never produces: version 2.0, fortran order, bool, scalar.
  auto npy = [](uint8_t major, const std::string& dict, std::span<const uint8_t> data) {
    std::string header = dict;
    const size_t fixed = major == 1 ? 10 : 12;
    while ((fixed + header.size() + 1) % 64 != 0) header += ' ';
    header += '\n';
    std::vector<uint8_t> out = {0x93, 'N', 'U', 'M', 'P', 'Y', major, 0};
    const uint32_t len = static_cast<uint32_t>(header.size());
    for (size_t k = 0; k < (major == 1 ? 2u : 4u); ++k) out.push_back((len >> (8 * k)) & 0xFF);
    out.insert(out.end(), header.begin(), header.end());
    out.insert(out.end(), data.begin(), data.end());
    return out;
  };
  const std::vector<uint8_t> f4 = {0, 0, 128, 63, 0, 0, 0, 64, 0, 0, 64, 64, 0, 0, 128, 64};
  Put("npy_fuzz", "f4_fortran_v2.npy",
      npy(2, "{'descr': '<f4', 'fortran_order': True, 'shape': (2, 2), }", f4));
  Put("npy_fuzz", "b1_scalar.npy", npy(1, "{'descr': '|b1', 'fortran_order': False, 'shape': (), }",
                                       std::vector<uint8_t>{1}));
  Put("npy_fuzz", "u8_v3.npy", npy(3, "{'descr': '<u8', 'fortran_order': False, 'shape': (1,), }",
                                   std::vector<uint8_t>{1, 2, 3, 4, 5, 6, 7, 8}));

  NpzWriter writer;
  writer.Add("a", NpyArray::FromDoubles({2, 3}, values));
  writer.Add("b", NpyArray::FromInt32s({2, 2}, ints));
  const fs::path npz = fuzz::ScratchDir() / "seed.npz";
  writer.Write(npz, {.compress = true});
  PutFile("npz_fuzz", "deflated.npz", npz);
  writer.Write(npz, {.compress = false});
  PutFile("npz_fuzz", "stored.npz", npz);

  SaveSuprModel(npz, TinyModel(), {.compress = true});
  PutFile("supr_model_fuzz", "tiny_deflated.npz", npz);
  PutFile("npz_fuzz", "tiny_model.npz", npz);
  SaveSuprModel(npz, TinyModel(), {.compress = false});
  PutFile("supr_model_fuzz", "tiny_stored.npz", npz);
}

void MeshSeeds() {
  VertexMatrix v(4, 3);
  v << 0, 0, 0, 0.1, 0, 0, 0, 0.1, 0, 0, 0, 0.1;
  FaceMatrix f(4, 3);
  f << 0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3;
  TriMesh mesh = MeshFromArrays(v, f);
  const fs::path dir = fuzz::ScratchDir();
  struct Variant {
    const char* target;
    const char* name;
    MeshWriteOptions options;
  };
  const Variant variants[] = {
      {"mesh_ply_fuzz", "binary.ply", {.binary = true, .vertex_normals = true}},
      {"mesh_ply_fuzz", "ascii.ply", {.binary = false, .vertex_normals = false}},
      {"mesh_ply_fuzz", "colors.ply", {.binary = false, .vertex_normals = true, .vertex_colors = true}},
      {"mesh_obj_fuzz", "tetra.obj", {.binary = false, .vertex_normals = true}},
      {"mesh_obj_fuzz", "plain.obj", {.binary = false, .vertex_normals = false}},
      {"mesh_stl_fuzz", "binary.stl", {.binary = true}},
      {"mesh_stl_fuzz", "ascii.stl", {.binary = false}},
  };
  for (const Variant& variant : variants) {
    const fs::path file = dir / variant.name;
    WriteMesh(file, mesh, variant.options);
    PutFile(variant.target, variant.name, file);
  }
}

void TriggerSeeds() {
  using namespace usb_trigger;
  BoxInfo info{0x0102, 100'000, 1'000'000'000, 1000, 4, "FS-0001"};
  BoxStatus status{BoxState::kRunning, 16'666'667, 100'000, 0, 12345, 987654321, 2};
  const std::vector<std::pair<std::string, usb_trigger::Frame>> frames = {
      {"get_info", MakeCommand(MessageType::kGetInfo, 1)},
      {"set_rate", MakeSetRate(2, 16'666'667)},
      {"set_width", MakeSetPulseWidth(3, 100'000)},
      {"set_count", MakeSetPulseCount(4, 600)},
      {"ack", MakeAck(5, MessageType::kArm)},
      {"nak", MakeNak(6, 0x05, NakCode::kWrongState)},
      {"info", MakeInfo(1, info)},
      {"status", MakeStatus(7, status)},
      {"pulse", MakePulseReport({42, 700'000'000})},
  };
  for (const auto& [name, frame] : frames) {
    Expected<std::vector<uint8_t>> bytes = EncodeFrame(frame);
    if (!bytes) throw Error("cannot encode " + name);
    Put("trigger_protocol_fuzz", name, *bytes);
  }
}
}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: make_fuzz_seeds <corpus folder>\n");
    return 2;
  }
  root = argv[1];
  try {
    SessionSeeds();
    CaptureConfigSeeds();
    RigAndBoardSeeds();
    ModelSeeds();
    MeshSeeds();
    TriggerSeeds();
    fuzz::WriteDeformerSeeds(fuzz::ScratchDir(), PutFile);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "make_fuzz_seeds: %s\n", e.what());
    return 1;
  }
  std::printf("seeds written to %s\n", root.c_str());
  return 0;
}
