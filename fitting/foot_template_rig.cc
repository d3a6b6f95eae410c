// The foot template's rig: the SUPR-Foot kinematic tree, its joint names, parameter checks and
// the skinning weights.
//
// Weights are built from smooth partitions of unity over the construction, then made sparse:
//   w_root  = S(height above a plane through the ankle tilted 20 deg up towards the toes)
//   forefoot share b = S(z from 0.50 L to 0.68 L)        (ankle vs ball)
//   toe share m_t: the web column's toe, or a Gaussian in x about toe t's axis (sigma 0.04 L)
//   toe activation a_t = S(z about toe t's MTP joint); distal d_t = S(along the free toe)
//   w_ankle = (1 - w_root)(1 - b),  w_ball = (1 - w_root) b (1 - sum_t m_t a_t),
//   w_prox_t = (1 - w_root) b m_t a_t (1 - d_t),  w_dist_t = (1 - w_root) b m_t a_t d_t,
// with S a smoothstep. Only the four largest per vertex are kept, renormalised to sum 1.
#include "core/options.h"
#include "fitting/foot_template.h"
#include "fitting/foot_template_internal.h"

#include <algorithm>
#include <cmath>
#include <numeric>

namespace footscan {
namespace {

double SmoothStep(double edge0, double edge1, double x) {
  const double t = std::clamp((x - edge0) / (edge1 - edge0), 0.0, 1.0);
  return t * t * (3 - 2 * t);
}

constexpr int kMaxJointsPerVertex = 4;

}  // namespace

void FootShapeParams::Check() const {
  OptionChecker check("FootShapeParams");
  check.InRange("length_m", length_m, 0.15, 0.40);
  check.InRange("ball_width_ratio", ball_width_ratio, 0.30, 0.48);
  check.InRange("heel_width_ratio", heel_width_ratio, 0.18, 0.32);
  check.InRange("arch_height_ratio", arch_height_ratio, 0.0, 0.12);
  check.InRange("instep_height_ratio", instep_height_ratio, 0.18, 0.32);
  check.InRange("ball_height_ratio", ball_height_ratio, 0.10, 0.20);
  for (size_t t = 0; t < toe_tip_ratio.size(); ++t) {
    check.InRange(fmt::format("toe_tip_ratio[{}]", t), toe_tip_ratio[t], 0.70, 1.0);
  }
  check.InRange("toe_thickness_scale", toe_thickness_scale, 0.7, 1.4);
  check.InRange("hallux_angle_rad", hallux_angle_rad, -0.1, 0.4);
  check.InRange("toe_splay_rad", toe_splay_rad, -0.1, 0.2);
  check.InRange("ball_obliquity_ratio", ball_obliquity_ratio, 0.0, 0.15);
  check.InRange("leg_width_ratio", leg_width_ratio, 0.18, 0.34);
  check.InRange("leg_depth_ratio", leg_depth_ratio, 0.22, 0.38);
  check.InRange("heel_protrusion_ratio", heel_protrusion_ratio, 0.02, 0.12);
  check.InRange("medial_bulge_ratio", medial_bulge_ratio, -0.03, 0.03);
  check.InRange("foot_curve_ratio", foot_curve_ratio, -0.04, 0.04);
  const double tip_max = *std::max_element(toe_tip_ratio.begin(), toe_tip_ratio.end());
  check.That("toe_tip_ratio", tip_max, tip_max > 0.999,
             "the longest toe must reach 1 (it defines the foot length)");
}

std::vector<int> FootJointParents() {
  std::vector<int> parents = {-1, kFootRoot, kFootAnkle};
  for (int t = 0; t < 5; ++t) {
    parents.push_back(kFootBall);
    parents.push_back(FootToeProximal(t));
  }
  return parents;
}

std::vector<std::string> FootJointNames(std::string_view side) {
  std::vector<std::string> names;
  for (const char* joint : {"root", "ankle", "ball"})
    names.push_back(fmt::format("{}_{}", side, joint));
  for (int t = 1; t <= 5; ++t) {
    names.push_back(fmt::format("{}_toe{}_proximal", side, t));
    names.push_back(fmt::format("{}_toe{}_distal", side, t));
  }
  return names;
}

namespace foot_internal {

Eigen::MatrixXd FootSkinningWeights(const FootShapeParams& p, const FootGeometry& geometry) {
  const double length = p.length_m;
  const Eigen::Index num_vertices = geometry.vertices.rows();
  Eigen::MatrixXd weights = Eigen::MatrixXd::Zero(num_vertices, kFootNumJoints);
  const Eigen::Vector3d ankle = geometry.joints.row(kFootAnkle).transpose();
  const double tilt = std::tan(0.35);
  for (Eigen::Index v = 0; v < num_vertices; ++v) {
    const Eigen::Vector3d x = geometry.vertices.row(v).transpose();
    const FootVertexInfo& info = geometry.info[v];
    const double above = x.y() - (ankle.y() + tilt * (x.z() - ankle.z()));
    const double root =
        info.region == FootRegion::kLeg ? 1.0 : SmoothStep(-0.03 * length, 0.05 * length, above);
    const bool toe_part = info.region == FootRegion::kToe || info.region == FootRegion::kWeb;
    const double forefoot = toe_part ? 1.0 : SmoothStep(0.50 * length, 0.68 * length, x.z());
    std::array<double, 5> share = info.toe_share;
    if (!toe_part) {
      double sum = 0;
      for (int t = 0; t < 5; ++t) {
        const double dx = (x.x() - geometry.toe_center_x[t]) / (0.04 * length);
        share[t] = std::exp(-0.5 * dx * dx);
        sum += share[t];
      }
      for (double& s : share) s /= sum;
    }
    double toes_total = 0;
    for (int t = 0; t < 5; ++t) {
      const double mtp_z = geometry.joints(FootToeProximal(t), 2);
      const double active = info.region == FootRegion::kToe ? 1.0
                            : info.region == FootRegion::kWeb
                                ? 0.9
                                : SmoothStep(mtp_z - 0.04 * length, mtp_z + 0.06 * length, x.z());
      const double ip = t == 0 ? 0.55 : 0.45;
      const double distal = info.region == FootRegion::kToe
                                ? SmoothStep(ip - 0.2, ip + 0.15, info.toe_fraction)
                                : 0.0;
      const double toe = (1 - root) * forefoot * share[t] * active;
      weights(v, FootToeProximal(t)) = toe * (1 - distal);
      weights(v, FootToeDistal(t)) = toe * distal;
      toes_total += share[t] * active;
    }
    weights(v, kFootRoot) = root;
    weights(v, kFootAnkle) = (1 - root) * (1 - forefoot);
    weights(v, kFootBall) = (1 - root) * forefoot * (1 - toes_total);
    // Keep the four largest, renormalise.
    std::array<int, kFootNumJoints> order;
    std::iota(order.begin(), order.end(), 0);
    std::stable_sort(order.begin(), order.end(),
                     [&](int a, int b) { return weights(v, a) > weights(v, b); });
    for (int k = kMaxJointsPerVertex; k < kFootNumJoints; ++k) weights(v, order[k]) = 0;
    for (int j = 0; j < kFootNumJoints; ++j) {
      if (weights(v, j) < 1e-4) weights(v, j) = 0;
    }
    weights.row(v) /= weights.row(v).sum();
  }
  return weights;
}

}  // namespace foot_internal

FootTemplate BuildFootTemplate(const FootShapeParams& params) {
  params.Check();
  const foot_internal::FootGeometry geometry = foot_internal::BuildFootGeometry(params);
  FootTemplate result;
  result.vertices = geometry.vertices;
  result.faces = geometry.faces;
  result.joints = geometry.joints;
  result.weights = foot_internal::FootSkinningWeights(params, geometry);
  result.parents = FootJointParents();
  result.joint_names = FootJointNames();
  result.leg_cut_loop = geometry.leg_cut_loop;
  return result;
}

}  // namespace footscan
