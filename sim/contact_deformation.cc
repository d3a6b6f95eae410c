#include "sim/contact_deformation.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <numbers>

#include "core/options.h"
#include "core/parallel.h"

namespace footscan {

void ContactOptions::Check() const {
  OptionChecker check("ContactOptions");
  check.GreaterEqual("heel_sink_m", heel_sink_m, 0.0);
  check.GreaterEqual("forefoot_sink_m", forefoot_sink_m, 0.0);
  check.InRange("sink_exponent", sink_exponent, 1e-3, 2.0);
  check.InRange("heel_region_max", heel_region_max, 0.01, 0.99);
  check.That("forefoot_region_min", forefoot_region_min,
             forefoot_region_min > heel_region_max && forefoot_region_min < forefoot_region_max,
             "must be in (heel_region_max, forefoot_region_max)");
  check.Less("forefoot_region_max", forefoot_region_max, 1.0);
  check.Greater("smoothing_radius_m", smoothing_radius_m, 0.0);
  check.Greater("rise_height_m", rise_height_m, 0.0);
  check.Greater("bulge_height_m", bulge_height_m, 0.0);
  check.GreaterEqual("max_bulge_gain", max_bulge_gain, 0.0);
  check.GreaterEqual("placement_iterations", placement_iterations, 1);
}

double RegionSink(double full_sink_m, double load_fraction, double share, double exponent) {
  const double load = std::clamp(load_fraction * share, 0.0, 1.0);
  return load > 0.0 ? full_sink_m * std::pow(load, exponent) : 0.0;
}

double MeshVolume(const VertexMatrix& vertices, const FaceMatrix& faces,
                  const Eigen::Vector3d& reference) {
  double volume = 0.0;
  for (int f = 0; f < faces.rows(); ++f) {
    const Eigen::Vector3d a = vertices.row(faces(f, 0)).transpose() - reference;
    const Eigen::Vector3d b = vertices.row(faces(f, 1)).transpose() - reference;
    const Eigen::Vector3d c = vertices.row(faces(f, 2)).transpose() - reference;
    volume += a.dot(b.cross(c));
  }
  return volume / 6.0;
}

namespace {

// The displaced-tissue field F and its horizontal gradient, from the penetrating vertices.
class TissueField {
 public:
  TissueField(const VertexMatrix& rigid, const FaceMatrix& faces, double radius_m)
      : radius_(radius_m) {
    std::vector<double> area(rigid.rows(), 0.0);
    for (int f = 0; f < faces.rows(); ++f) {
      const Eigen::Vector3d a = rigid.row(faces(f, 0)), b = rigid.row(faces(f, 1)),
                            c = rigid.row(faces(f, 2));
      const double horizontal = 0.5 * std::abs((b - a).cross(c - a).z());
      for (int k = 0; k < 3; ++k) area[faces(f, k)] += horizontal / 3.0;
    }
    for (int v = 0; v < rigid.rows(); ++v) {
      const double penetration = -rigid(v, 2);
      if (penetration <= 0.0) continue;
      points_.emplace_back(rigid(v, 0), rigid(v, 1));
      weights_.push_back(penetration * area[v]);
    }
  }

  bool empty() const { return points_.empty(); }

  // F(x) (metres) and grad F (dimensionless) at a horizontal position.
  void Evaluate(const Eigen::Vector2d& x, double* value, Eigen::Vector2d* gradient) const {
    const double inv_two_r2 = 0.5 / (radius_ * radius_);
    const double norm = 1.0 / (2.0 * std::numbers::pi * radius_ * radius_);
    const double cutoff2 = 25.0 * radius_ * radius_;  // 5 r: exp(-12.5) ~ 4e-6
    double f = 0.0;
    Eigen::Vector2d g = Eigen::Vector2d::Zero();
    for (size_t i = 0; i < points_.size(); ++i) {
      const Eigen::Vector2d d = x - points_[i];
      const double d2 = d.squaredNorm();
      if (d2 > cutoff2) continue;
      const double k = weights_[i] * norm * std::exp(-d2 * inv_two_r2);
      f += k;
      g -= k * 2.0 * inv_two_r2 * d;
    }
    *value = f;
    *gradient = g;
  }

 private:
  double radius_;
  std::vector<Eigen::Vector2d> points_;
  std::vector<double> weights_;
};

// Per-vertex displacement parts: the rise (or pressing) and the unit-gain bulge.
struct Displacement {
  VertexMatrix pressed;  // rigid vertices pressed and risen (no bulge)
  Eigen::Matrix<double, Eigen::Dynamic, 2, Eigen::RowMajor> bulge;  // per unit beta
};

Displacement ComputeDisplacement(const VertexMatrix& rigid, const TissueField& field,
                                 const ContactOptions& options) {
  Displacement out;
  out.pressed = rigid;
  out.bulge.setZero(rigid.rows(), 2);
  if (field.empty()) return out;
  const double h = options.rise_height_m;
  ParallelFor(0, static_cast<size_t>(rigid.rows()), [&](size_t index) {
    const Eigen::Index v = static_cast<Eigen::Index>(index);
    const double z = rigid(v, 2);
    double f = 0.0;
    Eigen::Vector2d gradient;
    field.Evaluate(Eigen::Vector2d(rigid(v, 0), rigid(v, 1)), &f, &gradient);
    if (z < 0.0) {
      out.pressed(v, 2) = 0.0;  // pressed onto the glass
    } else {
      out.pressed(v, 2) = z + f * (z / h) * std::exp(1.0 - z / h);
    }
    const double falloff = std::exp(-std::max(z, 0.0) / options.bulge_height_m);
    out.bulge.row(v) = -options.smoothing_radius_m * falloff * gradient.transpose();
  }, 64);
  return out;
}

VertexMatrix WithBulge(const Displacement& d, double beta) {
  VertexMatrix out = d.pressed;
  out.leftCols<2>() += beta * d.bulge;
  return out;
}

std::vector<uint8_t> ContactLabels(const VertexMatrix& vertices) {
  std::vector<uint8_t> labels(vertices.rows());
  for (int v = 0; v < vertices.rows(); ++v) labels[v] = vertices(v, 2) <= kContactEpsilonM;
  return labels;
}

}  // namespace

ContactDeformation DeformOnGlass(const VertexMatrix& fine_rigid, const FaceMatrix& fine_faces,
                                 const VertexMatrix& coarse_rigid, const ContactOptions& options) {
  options.Check();
  ContactDeformation result;
  const TissueField field(fine_rigid, fine_faces, options.smoothing_radius_m);
  const Displacement fine = ComputeDisplacement(fine_rigid, field, options);
  const Displacement coarse = ComputeDisplacement(coarse_rigid, field, options);
  result.max_penetration_m = std::max(0.0, -fine_rigid.col(2).minCoeff());

  const Eigen::Vector3d reference = fine_rigid.colwise().mean().transpose();
  result.rigid_volume_m3 = MeshVolume(fine_rigid, fine_faces, reference);
  double beta = 0.0;
  const double v0 = MeshVolume(fine.pressed, fine_faces, reference);
  result.pressed_volume_m3 = v0;
  if (options.preserve_volume && !field.empty()) {
    // The volume is nearly linear in beta (small displacements): one secant step from 0 and 1.
    const double v1 = MeshVolume(WithBulge(fine, 1.0), fine_faces, reference);
    if (std::abs(v1 - v0) > 1e-15) {
      beta = std::clamp((result.rigid_volume_m3 - v0) / (v1 - v0), 0.0, options.max_bulge_gain);
    }
  }
  result.bulge_gain = beta;
  result.fine_vertices = WithBulge(fine, beta);
  result.coarse_vertices = WithBulge(coarse, beta);
  result.deformed_volume_m3 = MeshVolume(result.fine_vertices, fine_faces, reference);
  result.fine_contact = ContactLabels(result.fine_vertices);
  result.coarse_contact = ContactLabels(result.coarse_vertices);
  for (int f = 0; f < fine_faces.rows(); ++f) {
    if (!result.fine_contact[fine_faces(f, 0)] || !result.fine_contact[fine_faces(f, 1)] ||
        !result.fine_contact[fine_faces(f, 2)]) {
      continue;
    }
    const Eigen::Vector3d a = result.fine_vertices.row(fine_faces(f, 0)),
                          b = result.fine_vertices.row(fine_faces(f, 1)),
                          c = result.fine_vertices.row(fine_faces(f, 2));
    result.contact_area_m2 += 0.5 * (b - a).cross(c - a).norm();
  }
  return result;
}

namespace {

// Lowest vertex (index) among those whose length fraction lies in [low, high].
int LowestIn(const VertexMatrix& vertices, const Eigen::VectorXd& fraction, double low,
             double high) {
  int best = -1;
  for (int v = 0; v < vertices.rows(); ++v) {
    if (fraction[v] < low || fraction[v] > high) continue;
    if (best < 0 || vertices(v, 2) < vertices(best, 2)) best = v;
  }
  if (best < 0) throw FailedPrecondition("SimulateFootFrame: a support region has no vertices");
  return best;
}

}  // namespace

FootFrame SimulateFootFrame(const Subject& subject, const MotionFrame& frame,
                            const ContactOptions& options) {
  options.Check();
  FootFrame out;
  out.params = subject.Params(frame.pose);
  out.params.trans = frame.trans;
  const SuprOutput posed = subject.evaluator->Evaluate(out.params);
  const VertexMatrix fine_model = subject.subdivision->Apply(posed.vertices);
  const Eigen::VectorXd fine_fraction =
      subject.subdivision->fine_from_coarse * subject.length_fraction();

  const double heel_sink = RegionSink(options.heel_sink_m, frame.load_fraction, frame.heel_share,
                                      options.sink_exponent);
  const double forefoot_sink = RegionSink(options.forefoot_sink_m, frame.load_fraction,
                                          frame.forefoot_share, options.sink_exponent);
  out.forefoot_target_z_m = -forefoot_sink;
  Rigid3d world_from_model = subject.world_from_model;
  for (int iteration = 0; iteration < options.placement_iterations; ++iteration) {
    const VertexMatrix fine = TransformVertices(world_from_model, fine_model);
    const int heel = LowestIn(fine, fine_fraction, -1.0, options.heel_region_max);
    const int ball = LowestIn(fine, fine_fraction, options.forefoot_region_min,
                              options.forefoot_region_max);
    const Eigen::Vector3d h = fine.row(heel), b = fine.row(ball);
    const double dx = h.x() - b.x();  // < 0: the heel is behind the ball
    out.heel_target_z_m =
        frame.heel_lift_rad > 0.0 ? -forefoot_sink + std::tan(frame.heel_lift_rad) * -dx
                                  : -heel_sink;
    // Pitch about world y through the ball: z' = z - dx_rel * delta (small angle, iterated).
    const double delta = ((h.z() - b.z()) - (out.heel_target_z_m - out.forefoot_target_z_m)) / dx;
    const Eigen::Matrix3d pitch = Eigen::AngleAxisd(delta, Eigen::Vector3d::UnitY()).matrix();
    const Eigen::Vector3d pivot = b;
    Rigid3d correction(Eigen::Quaterniond(pitch), pivot - pitch * pivot);
    world_from_model = correction * world_from_model;
    const VertexMatrix pitched = TransformVertices(world_from_model, fine_model);
    const int ball_after = LowestIn(pitched, fine_fraction, options.forefoot_region_min,
                                    options.forefoot_region_max);
    world_from_model = Rigid3d(Eigen::Quaterniond::Identity(),
                               Eigen::Vector3d(0, 0, out.forefoot_target_z_m -
                                                         pitched(ball_after, 2))) *
                       world_from_model;
  }
  out.world_from_model = world_from_model;
  out.coarse_rigid = TransformVertices(world_from_model, posed.vertices);
  out.fine_rigid = TransformVertices(world_from_model, fine_model);
  out.deformation =
      DeformOnGlass(out.fine_rigid, subject.subdivision->fine_faces, out.coarse_rigid, options);
  if (subject.shank) {
    // The leg cut follows the root joint alone: its posed y axis is the shank's.
    const Eigen::Vector3d axis = world_from_model.rotation *
                                 (posed.joint_transforms[0].leftCols<3>() * Eigen::Vector3d::UnitY());
    out.shank = MakeShankMesh(out.deformation.fine_vertices, subject.leg_cut_loop, axis,
                              subject.shank_top_m, subject.shank_rings);
  }
  return out;
}

}  // namespace footscan
