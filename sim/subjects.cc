#include "sim/subjects.h"

#include <fmt/format.h>

#include <algorithm>
#include <mutex>
#include <random>

#include "core/options.h"

namespace footscan {

void SubjectOptions::Check() const {
  OptionChecker check("SubjectOptions");
  check.GreaterEqual("num_betas", num_betas, 0);
  check.GreaterEqual("beta_sigma", beta_sigma, 0.0);
  check.Greater("beta_clip", beta_clip, 0.0);
  check.InRange("subdivision_levels", subdivision_levels, 0, 3);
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
