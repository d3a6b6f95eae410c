#include "viewer/truth_deformation.h"

#include <fmt/format.h>

#include "core/error.h"
#include "sim/subjects.h"

namespace footscan {

struct TruthDeformation::Model {
  Subject subject;
};

TruthDeformation::TruthDeformation(const TruthSubject& truth_subject) {
  SubjectOptions options;
  options.side = ParseFootSide(truth_subject.side);
  options.subdivision_levels = truth_subject.subdivision_levels;
  options.num_betas = 0;  // the frame's own parameters are evaluated, not the sampled shape
  auto model = std::make_unique<Model>();
  model->subject = MakeSubject(options);
  const Subject& subject = model->subject;
  if (subject.num_vertices() != truth_subject.num_model_vertices ||
      subject.num_fine_vertices() != truth_subject.num_fine_vertices) {
    throw InvalidArgument(fmt::format(
        "the truth's subject {} has {} model and {} fine vertices, the built-in {} foot {} and "
        "{}: its model is not the built-in one, so its rigid mesh cannot be recomputed",
        truth_subject.name, truth_subject.num_model_vertices, truth_subject.num_fine_vertices,
        truth_subject.side, subject.num_vertices(), subject.num_fine_vertices()));
  }
  model_ = std::move(model);
}

TruthDeformation::~TruthDeformation() = default;

Eigen::VectorXd TruthDeformation::Magnitude(const TruthFrameset& frameset) const {
  const Subject& subject = model_->subject;
  if (frameset.fine_vertices.rows() != subject.num_fine_vertices()) {
    throw InvalidArgument(fmt::format("truth frameset {}: {} fine vertices, expected {}",
                                      frameset.frameset, frameset.fine_vertices.rows(),
                                      subject.num_fine_vertices()));
  }
  const SuprOutput posed = subject.evaluator->Evaluate(frameset.params);
  const VertexMatrix rigid =
      TransformVertices(frameset.world_from_model, subject.subdivision->Apply(posed.vertices));
  return (frameset.fine_vertices - rigid).rowwise().norm();
}

}  // namespace footscan
