#include "sim/subjects.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <mutex>
#include <random>
#include <utility>

#include "core/error.h"
#include "core/options.h"

namespace footscan {

void SubjectOptions::Check() const {
  OptionChecker check("SubjectOptions");
  check.GreaterEqual("num_betas", num_betas, 0);
  check.GreaterEqual("beta_sigma", beta_sigma, 0.0);
  check.Greater("beta_clip", beta_clip, 0.0);
  check.InRange("subdivision_levels", subdivision_levels, 0, 3);
  check.Greater("shank_top_m", shank_top_m, 0.0);
  check.InRange("shank_rings", shank_rings, 1, 32);
}

std::shared_ptr<const SuprModel> DefaultRightFootModel() {
  static std::mutex mutex;
  static std::shared_ptr<const SuprModel> model;
  std::lock_guard<std::mutex> lock(mutex);
  if (!model) model = std::make_shared<const SuprModel>(BuildFootModel().model);
  return model;
}

Eigen::VectorXd Subject::SidePose(const Eigen::VectorXd& right_pose) const {
  Eigen::VectorXd pose = right_pose;
  if (side == FootSide::kLeft) {
    for (int j = 0; j < pose.size() / 3; ++j) {
      pose[3 * j + 1] = -pose[3 * j + 1];
      pose[3 * j + 2] = -pose[3 * j + 2];
    }
  }
  return pose;
}

SuprParams Subject::Params(const Eigen::VectorXd& right_pose) const {
  if (right_pose.size() != 3 * model->num_joints()) {
    throw InvalidArgument(fmt::format("Subject::Params: pose has {} values, the model needs {}",
                                      right_pose.size(), 3 * model->num_joints()));
  }
  SuprParams params;
  params.pose = SidePose(right_pose);
  params.betas = betas;
  return params;
}

VertexMatrix TransformVertices(const Rigid3d& world_from_model, const VertexMatrix& vertices) {
  const Eigen::Matrix3d rotation = world_from_model.rotation.toRotationMatrix();
  VertexMatrix out = vertices * rotation.transpose();
  out.rowwise() += world_from_model.translation.transpose();
  return out;
}

std::vector<int> SingleBoundaryLoop(const FaceMatrix& faces) {
  // Directed face edges; a boundary edge's reverse is in no face.
  std::map<std::pair<int, int>, int> count;
  for (Eigen::Index f = 0; f < faces.rows(); ++f) {
    for (int c = 0; c < 3; ++c) ++count[{faces(f, c), faces(f, (c + 1) % 3)}];
  }
  std::map<int, int> next;
  for (const auto& [edge, n] : count) {
    if (count.find({edge.second, edge.first}) == count.end()) next[edge.first] = edge.second;
  }
  if (next.empty()) throw FailedPrecondition("SingleBoundaryLoop: the mesh is closed");
  std::vector<int> loop = {next.begin()->first};
  while (loop.size() <= next.size()) {
    const auto found = next.find(loop.back());
    if (found == next.end()) throw FailedPrecondition("SingleBoundaryLoop: a border is not a loop");
    if (found->second == loop.front()) break;
    loop.push_back(found->second);
  }
  if (loop.size() != next.size()) {
    throw FailedPrecondition(fmt::format("SingleBoundaryLoop: {} boundary edges, but the loop "
                                         "through vertex {} has {}: expected one loop",
                                         next.size(), loop.front(), loop.size()));
  }
  return loop;
}

ShankMesh MakeShankMesh(const VertexMatrix& vertices, const std::vector<int>& loop,
                        const Eigen::Vector3d& axis, double top_m, int rings) {
  const Eigen::Vector3d a = axis.normalized();
  if (loop.size() < 3 || rings < 1 || !(a.z() > 0.1)) {
    throw InvalidArgument(fmt::format("MakeShankMesh: needs a loop of >= 3 vertices (got {}), "
                                      ">= 1 ring (got {}) and an upward axis (z {})",
                                      loop.size(), rings, a.z()));
  }
  const int n = static_cast<int>(loop.size());
  double s_top = 0.0;  // the least shift putting every top-ring vertex at z >= top_m
  for (int id : loop) s_top = std::max(s_top, (top_m - vertices(id, 2)) / a.z());
  ShankMesh shank;
  shank.vertices.resize((rings + 1) * n + 1, 3);
  for (int k = 0; k <= rings; ++k) {
    const double t = static_cast<double>(k) / rings;
    const Eigen::RowVector3d shift = (s_top * t * t * a).transpose();
    for (int i = 0; i < n; ++i) shank.vertices.row(k * n + i) = vertices.row(loop[i]) + shift;
  }
  shank.vertices.row((rings + 1) * n) = shank.vertices.middleRows(rings * n, n).colwise().mean();
  // loop[i] -> loop[i + 1] is a foot face's edge, so the shank's face there has i + 1 -> i.
  shank.faces.resize(2 * rings * n + n, 3);
  Eigen::Index f = 0;
  for (int k = 0; k < rings; ++k) {
    for (int i = 0; i < n; ++i) {
      const int lo_i = k * n + i, lo_j = k * n + (i + 1) % n;
      const int hi_i = lo_i + n, hi_j = lo_j + n;
      shank.faces.row(f++) << lo_j, lo_i, hi_i;
      shank.faces.row(f++) << lo_j, hi_i, hi_j;
    }
  }
  const int centre = (rings + 1) * n;
  for (int i = 0; i < n; ++i) shank.faces.row(f++) << rings * n + (i + 1) % n, rings * n + i, centre;
  return shank;
}

void WeldShank(const VertexMatrix& foot_vertices, const FaceMatrix& foot_faces,
               const std::vector<int>& loop, const ShankMesh& shank, VertexMatrix& vertices,
               FaceMatrix& faces) {
  const Eigen::Index n = static_cast<Eigen::Index>(loop.size());
  const Eigen::Index foot_count = foot_vertices.rows();
  vertices.resize(foot_count + shank.vertices.rows() - n, 3);
  vertices.topRows(foot_count) = foot_vertices;
  vertices.bottomRows(shank.vertices.rows() - n) = shank.vertices.bottomRows(shank.vertices.rows() - n);
  faces.resize(foot_faces.rows() + shank.faces.rows(), 3);
  faces.topRows(foot_faces.rows()) = foot_faces;
  for (Eigen::Index f = 0; f < shank.faces.rows(); ++f) {
    for (int c = 0; c < 3; ++c) {
      const int v = shank.faces(f, c);
      faces(foot_faces.rows() + f, c) =
          v < n ? loop[static_cast<size_t>(v)] : static_cast<int>(foot_count + v - n);
    }
  }
}

Subject MakeSubject(std::shared_ptr<const SuprModel> right_model, const SubjectOptions& options) {
  options.Check();
  if (options.num_betas > right_model->num_shape_coeffs()) {
    throw InvalidArgument(fmt::format("SubjectOptions::num_betas = {}: must be <= the model's {} "
                                      "shape coefficients", options.num_betas,
                                      right_model->num_shape_coeffs()));
  }
  Subject subject;
  subject.side = options.side;
  subject.name = fmt::format("{}-seed{}", FootSideName(options.side), options.seed);
  subject.model = options.side == FootSide::kRight
                      ? right_model
                      : std::make_shared<const SuprModel>(MirrorFootModel(*right_model));
  subject.evaluator = std::make_shared<const SuprEvaluator>(*subject.model);
  // Same draws for both sides: a left subject mirrors the right one of its seed.
  std::mt19937_64 rng(options.seed * 0x9E3779B97F4A7C15ull + 17);
  std::normal_distribution<double> normal(0.0, 1.0);
  subject.betas.resize(options.num_betas);
  for (int k = 0; k < options.num_betas; ++k) {
    subject.betas[k] = std::clamp(options.beta_sigma * normal(rng), -options.beta_clip,
                                  options.beta_clip);
  }
  subject.subdivision = std::make_shared<const SubdivisionMap>(BuildLoopSubdivision(
      subject.model->faces, subject.model->num_vertices(), options.subdivision_levels));
  subject.shank = options.shank;
  subject.shank_top_m = options.shank_top_m;
  subject.shank_rings = options.shank_rings;
  if (options.shank) subject.leg_cut_loop = SingleBoundaryLoop(subject.subdivision->fine_faces);

  // Rest placement: lowest vertex on the glass, bounding box centred on the plate.
  const SuprOutput rest =
      subject.evaluator->Evaluate(subject.Params(Eigen::VectorXd::Zero(3 * subject.model->num_joints())));
  const Eigen::Matrix3d rotation = WorldFromModelRotation();
  const VertexMatrix rotated = rest.vertices * rotation.transpose();
  const Eigen::Vector3d low = rotated.colwise().minCoeff(), high = rotated.colwise().maxCoeff();
  subject.world_from_model =
      Rigid3d(Eigen::Quaterniond(rotation),
              Eigen::Vector3d(-0.5 * (low.x() + high.x()), -0.5 * (low.y() + high.y()), -low.z()));
  subject.foot_length_m = high.x() - low.x();
  subject.length_fraction_ = (rotated.col(0).array() - low.x()) / subject.foot_length_m;
  return subject;
}

Subject MakeSubject(const SubjectOptions& options) {
  return MakeSubject(DefaultRightFootModel(), options);
}

}  // namespace footscan
