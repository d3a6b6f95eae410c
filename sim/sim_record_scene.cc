#include "sim/sim_record_scene.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include "core/error.h"
#include "sim/contact_deformation.h"
#include "sim/scene_primitives.h"

namespace footscan {

namespace {

constexpr double kPaperBlack = 0.05;  // albedo of the printed black
constexpr double kPaperWhite = 0.85;  // and of the paper
constexpr double kSingleSidedThicknessM = 0.001;

Rig SelectCameras(const Rig& full, const std::vector<camera_id_t>& ids) {
  if (ids.empty()) return full;
  Rig rig = full;
  rig.cameras.clear();
  for (camera_id_t id : ids) {
    const RigCamera& camera = full.Camera(id);  // NotFound listing the ids there are
    for (const RigCamera& c : rig.cameras) {
      if (c.id == id) throw InvalidArgument(fmt::format("SimScene::cameras: id {} twice", id));
    }
    rig.cameras.push_back(camera);
  }
  std::stable_sort(rig.cameras.begin(), rig.cameras.end(),
                   [&](const RigCamera& a, const RigCamera& b) { return a.id < b.id; });
  return rig;
}

}  // namespace

BoardFaceTextures MakeBoardFaceTextures(const BoardDefinition& board, int pixels_per_square) {
  BoardFaceTextures textures;
  textures.board = board;
  textures.front = std::make_shared<const BoardTexture>(
      RenderBoardTexture(board, BoardFace::kFront, pixels_per_square));
  if (board.double_sided) {
    textures.back = std::make_shared<const BoardTexture>(
        RenderBoardTexture(board, BoardFace::kBack, pixels_per_square));
  }
  return textures;
}

SceneMesh MakeFootSceneMesh(const Subject& subject, const FootFrame& foot) {
  SceneMesh mesh;
  mesh.name = "foot";
  if (foot.shank.vertices.rows() > 0) {  // foot and shank as one closed surface
    WeldShank(foot.deformation.fine_vertices, subject.subdivision->fine_faces,
              subject.leg_cut_loop, foot.shank, mesh.vertices, mesh.faces);
  } else {
    mesh.vertices = foot.deformation.fine_vertices;
    mesh.faces = subject.subdivision->fine_faces;
  }
  mesh.albedo = 0.6;  // skin, foot and shank alike
  return mesh;
}

SceneMesh MakeBoardSceneMesh(const BoardFaceTextures& textures, const Rigid3d& world_from_board) {
  const BoardDefinition& board = textures.board;
  const double thickness = board.double_sided ? board.Thickness() : kSingleSidedThicknessM;
  SceneMesh mesh = MakeBoxMesh(Eigen::Vector3d(-board.margin_m, -board.margin_m, 0.0),
                               Eigen::Vector3d(board.PatternWidth() + board.margin_m,
                                               board.PatternHeight() + board.margin_m, thickness));
  for (Eigen::Index v = 0; v < mesh.vertices.rows(); ++v) {
    const Eigen::Vector3d p = mesh.vertices.row(v).transpose();
    mesh.vertices.row(v) = (world_from_board * p).transpose();
  }
  mesh.name = board.id;
  mesh.foreground = false;
  mesh.smooth_shading = false;
  const Rigid3d board_from_world = world_from_board.Inverse();
  const Rigid3d back_from_board =
      board.double_sided ? FrontFromBack(board).Inverse() : Rigid3d();
  mesh.albedo_function = [board_from_world, back_from_board, thickness,
                          front = textures.front, back = textures.back](const Eigen::Vector3d& p) {
    const Eigen::Vector3d in_board = board_from_world * p;
    double grey = 1.0;  // the slab's edges are white
    if (in_board.z() < 0.5 * thickness) {
      grey = front->Sample(in_board.x(), in_board.y());
    } else if (back) {
      const Eigen::Vector3d in_back = back_from_board * in_board;
      grey = back->Sample(in_back.x(), in_back.y());
    }
    return kPaperBlack + (kPaperWhite - kPaperBlack) * grey;
  };
  return mesh;
}

SimSceneRenderer::SimSceneRenderer(SimScene scene) : scene_(std::move(scene)) {
  scene_.Check();
  RigLayout layout = MakeRigLayout(scene_.rig);
  rig_ = SelectCameras(layout.rig, scene_.cameras);
  projectors_ = std::move(layout.projectors);
  if (scene_.kind == SimSceneKind::kFoot) {
    subject_ = MakeSubject(scene_.subject);
    num_framesets_ = scene_.frames;
  } else {
    calib_ = MakeCalibScene(rig_, scene_.calibration);
    num_framesets_ = static_cast<int>(calib_->poses.size());
    if (scene_.max_framesets > 0) num_framesets_ = std::min(num_framesets_, scene_.max_framesets);
    for (const BoardDefinition& board : calib_->boards) {
      boards_.push_back(MakeBoardFaceTextures(board));
    }
  }
}

SimSceneRenderer::~SimSceneRenderer() = default;

double SimSceneRenderer::TimeOf(int frameset) const {
  const double t = frameset / scene_.rig.frame_rate_hz;
  return scene_.kind == SimSceneKind::kFoot ? scene_.start_s + t : t;
}

RenderOptions SimSceneRenderer::RenderOptionsFor(int frameset) const {
  RenderOptions options = scene_.render;
  options.frame_index = static_cast<uint64_t>(frameset);
  return options;
}

Scene SimSceneRenderer::MakeScene(int frameset, std::optional<TruthFrameset>* truth) const {
  if (frameset < 0 || frameset >= num_framesets_) {
    throw InvalidArgument(
        fmt::format("SimSceneRenderer: frameset {} is not in [0, {})", frameset, num_framesets_));
  }
  Scene scene;
  scene.ambient_irradiance = scene_.ambient_irradiance;
  if (scene_.projectors) scene.projectors = projectors_;
  if (subject_) {
    MotionOptions motion = scene_.motion;
    motion.frame_rate_hz = scene_.rig.frame_rate_hz;
    const MotionFrame frame = EvaluateMotion(motion, TimeOf(frameset));
    const FootFrame foot = SimulateFootFrame(*subject_, frame);
    scene.meshes.push_back(MakeFootSceneMesh(*subject_, foot));
    if (truth != nullptr) {
      *truth = MakeTruthFrameset(static_cast<frameset_id_t>(frameset), frame, foot,
                                 subject_->subdivision->fine_faces);
    }
  } else {
    const CalibBoardPose& pose = calib_->poses[static_cast<size_t>(frameset)];
    for (const BoardFaceTextures& board : boards_) {
      if (board.board.id == pose.board_id) {
        scene.meshes.push_back(MakeBoardSceneMesh(board, pose.world_from_board));
      }
    }
    if (truth != nullptr) truth->reset();
  }
  return scene;
}

FramesetRender SimSceneRenderer::Render(int frameset, std::optional<TruthFrameset>* truth) const {
  return RenderFrameset(MakeScene(frameset, truth), rig_, RenderOptionsFor(frameset));
}

GroundTruth SimSceneRenderer::TruthHeader() const {
  GroundTruth truth;
  truth.kind = std::string(SimSceneKindName(scene_.kind));
  truth.rig = rig_;
  if (subject_) {
    truth.subject = MakeTruthSubject(*subject_);
    return truth;
  }
  TruthCalibration calibration;
  calibration.boards = calib_->boards;
  for (const CalibBoardPose& pose : calib_->poses) {
    if (pose.frameset < num_framesets_) calibration.poses.push_back(pose);
  }
  for (const BoardSighting& sighting : calib_->sightings) {
    if (sighting.frameset < num_framesets_) calibration.sightings.push_back(sighting);
  }
  truth.calibration = std::move(calibration);
  return truth;
}

}  // namespace footscan
