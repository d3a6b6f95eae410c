#include "fitting/supr_test_body.h"

#include <Eigen/Geometry>
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <utility>

#include "core/error.h"

namespace footscan {

namespace {

using Eigen::Vector3d;

// Model frame (SMPL-X): metres, y up, z forward, +x the body's left; the floor is y = 0.
struct JointSpec {
  std::string name;
  int parent = -1;
  Vector3d position = Vector3d::Zero();
  double radius_start = 0, radius_end = 0;  // of the tube from the parent to this joint (m)
  double aspect = 1.0;                      // cross-section width / height
  double density = 1.0;                     // vertex density relative to the body's
};

// A tapered tube of vertex rings from `start` to `end`. Its vertices belong to `owner`,
// blended with `blend_start` near the start and `blend_end` near the end (-1: none). The
// first ring is centred on joint `start_joint`, the last on `end_joint` (-1: a tip).
struct Tube {
  int owner, start_joint, end_joint, blend_start, blend_end;
  Vector3d start, end;
  double radius_start, radius_end, aspect, density;
};

constexpr int kFingers = 5;  // SMPL-X order
constexpr const char* kFingerNames[kFingers] = {"index", "middle", "pinky", "ring", "thumb"};
constexpr double kMaxBlend = 0.45;  // weight of the neighbouring joint at a tube's end
constexpr double kBlendLength = 0.25;  // fraction of a tube over which the blend ramps

std::vector<JointSpec> BodyJoints() {
  std::vector<JointSpec> j(kSuprBodyJoints);
  auto set = [&](int id, std::string name, int parent, Vector3d p, double r0, double r1,
                 double aspect = 1.0, double density = 1.0) {
    j[id] = JointSpec{std::move(name), parent, p, r0, r1, aspect, density};
  };
  set(0, "pelvis", -1, {0, 0.95, 0}, 0, 0);
  set(3, "spine1", 0, {0, 1.06, -0.01}, 0.12, 0.12, 1.3);
  set(6, "spine2", 3, {0, 1.18, -0.01}, 0.12, 0.13, 1.4);
  set(9, "spine3", 6, {0, 1.32, -0.01}, 0.13, 0.14, 1.4);
  set(12, "neck", 9, {0, 1.50, -0.01}, 0.07, 0.055);
  set(15, "head", 12, {0, 1.60, 0.0}, 0.055, 0.06, 1.0, 1.5);
  set(22, "jaw", 15, {0, 1.58, 0.04}, 0.04, 0.04, 1.2, 1.5);
  set(23, "left_eye_smplhf", 15, {0.032, 1.67, 0.08}, 0.015, 0.014, 1.0, 3.0);
  set(24, "right_eye_smplhf", 15, {-0.032, 1.67, 0.08}, 0.015, 0.014, 1.0, 3.0);
  for (int s = 0; s < 2; ++s) {
    const double x = s == 0 ? 1.0 : -1.0;  // left (+x), right
    const std::string side = s == 0 ? "left_" : "right_";
    set(1 + s, side + "hip", 0, {0.09 * x, 0.88, 0}, 0.10, 0.085);
    set(4 + s, side + "knee", 1 + s, {0.10 * x, 0.50, 0.01}, 0.085, 0.055);
    set(7 + s, side + "ankle", 4 + s, {0.11 * x, 0.09, -0.02}, 0.05, 0.035);
    set(10 + s, side + "foot", 7 + s, {0.12 * x, 0.03, 0.11}, 0.035, 0.03, 1.7, 1.2);
    set(13 + s, side + "collar", 9, {0.07 * x, 1.42, -0.01}, 0.06, 0.06);
    set(16 + s, side + "shoulder", 13 + s, {0.18 * x, 1.43, -0.02}, 0.06, 0.055);
    set(18 + s, side + "elbow", 16 + s, {0.45 * x, 1.43, -0.03}, 0.05, 0.04);
    set(20 + s, side + "wrist", 18 + s, {0.70 * x, 1.43, -0.02}, 0.04, 0.028, 1.6);
    const Vector3d wrist(0.70 * x, 1.43, -0.02);
    const double base_x[kFingers] = {0.085, 0.09, 0.075, 0.085, 0.025};
    const double base_z[kFingers] = {0.03, 0.01, -0.03, -0.01, 0.035};
    const double seg[kFingers][2] = {
        {0.04, 0.025}, {0.045, 0.028}, {0.03, 0.02}, {0.04, 0.026}, {0.035, 0.03}};
    for (int f = 0; f < kFingers; ++f) {
      const int first = 25 + 15 * s + 3 * f;
      const Vector3d dir = f == 4 ? Vector3d(0.6 * x, -0.1, 0.8).normalized() : Vector3d(x, 0, 0);
      const Vector3d p1 = wrist + Vector3d(base_x[f] * x, f == 4 ? -0.01 : 0.0, base_z[f]);
      const Vector3d p2 = p1 + seg[f][0] * dir, p3 = p2 + seg[f][1] * dir;
      const std::string finger = side + kFingerNames[f];
      set(first, finger + "1", 20 + s, p1, 0.02, 0.01, 1.0, 3.0);
      set(first + 1, finger + "2", first, p2, 0.009, 0.008, 1.0, 3.0);
      set(first + 2, finger + "3", first + 1, p3, 0.008, 0.007, 1.0, 3.0);
    }
    const Vector3d ball(0.12 * x, 0.03, 0.11);
    const double toe_x[5] = {-0.03, -0.012, 0.0, 0.012, 0.024};  // big toe (medial) first
    const double toe_z[5] = {0.03, 0.025, 0.018, 0.01, 0.0};
    const double toe_len[5] = {0.028, 0.02, 0.018, 0.016, 0.014};
    const double toe_r[5] = {0.013, 0.009, 0.0085, 0.008, 0.0075};
    for (int t = 0; t < 5; ++t) {
      const int proximal = 55 + 10 * s + 2 * t;
      const Vector3d p1 = ball + Vector3d(toe_x[t] * x, -0.008, toe_z[t]);
      const Vector3d p2 = p1 + Vector3d(0, -0.004, toe_len[t]);
      const std::string toe = fmt::format("{}toe{}_", side, t + 1);
      set(proximal, toe + "proximal", 10 + s, p1, toe_r[t] * 1.2, toe_r[t], 1.3, 1.5);
      set(proximal + 1, toe + "distal", proximal, p2, toe_r[t], toe_r[t] * 0.9, 1.3, 1.5);
    }
  }
  return j;
}

// One tube per bone, one past every leaf joint (tips), and a heel behind each ankle.
std::vector<Tube> BodyTubes(const std::vector<JointSpec>& joints) {
  std::vector<Tube> tubes;
  std::vector<int> children(joints.size(), 0);
  for (size_t j = 1; j < joints.size(); ++j) {
    const JointSpec& c = joints[j];
    const int p = c.parent;
    ++children[p];
    tubes.push_back(Tube{p, p, static_cast<int>(j), joints[p].parent, static_cast<int>(j),
                         joints[p].position, c.position, c.radius_start, c.radius_end, c.aspect,
                         c.density});
  }
  auto tip = [&](int j, Vector3d end, double r0, double r1, double aspect, double density) {
    tubes.push_back(Tube{j, j, -1, joints[j].parent, -1, joints[j].position, end, r0, r1, aspect,
                         density});
  };
  for (size_t j = 1; j < joints.size(); ++j) {
    if (children[j] > 0) continue;
    const JointSpec& leaf = joints[j];
    const Vector3d dir = (leaf.position - joints[leaf.parent].position).normalized();
    const double length = j == 22 ? 0.07 : j == 23 || j == 24 ? 0.012 : 0.02;
    tip(static_cast<int>(j), leaf.position + length * dir, leaf.radius_end,
        0.5 * leaf.radius_end, leaf.aspect, leaf.density);
  }
  tip(15, {0, 1.82, 0.0}, 0.075, 0.035, 0.9, 1.5);  // the head
  for (int s = 0; s < 2; ++s) {
    const double x = s == 0 ? 1.0 : -1.0;
    tip(7 + s, {0.11 * x, 0.035, -0.075}, 0.035, 0.025, 1.2, 1.2);  // the heel
  }
  return tubes;
}

struct RingLayout {
  std::vector<std::vector<int>> ring_sizes;  // per tube, per ring
  int total = 0;
};

RingLayout LayoutRings(const std::vector<Tube>& tubes, double spacing_m) {
  RingLayout layout;
  for (const Tube& tube : tubes) {
    const double length = (tube.end - tube.start).norm();
    const int rings = std::max(2, static_cast<int>(std::ceil(length * tube.density / spacing_m)) + 1);
    std::vector<int> sizes;
    for (int r = 0; r < rings; ++r) {
      const double t = r / (rings - 1.0);
      const double radius = tube.radius_start + t * (tube.radius_end - tube.radius_start);
      const double girth = M_PI * radius * (std::sqrt(tube.aspect) + 1.0 / std::sqrt(tube.aspect));
      sizes.push_back(std::max(6, static_cast<int>(std::lround(girth * tube.density / spacing_m))));
      layout.total += sizes.back();
    }
    layout.ring_sizes.push_back(std::move(sizes));
  }
  return layout;
}

// The largest layout with at most kSuprBodyVertices vertices (bisection on the spacing); the
// remaining vertices go to the middle ring of the head's tube.
RingLayout ExactLayout(const std::vector<Tube>& tubes) {
  double lo = 0.002, hi = 0.1;  // spacing: lo gives too many vertices, hi too few
  for (int it = 0; it < 60; ++it) {
    const double mid = 0.5 * (lo + hi);
    (LayoutRings(tubes, mid).total > kSuprBodyVertices ? lo : hi) = mid;
  }
  RingLayout layout = LayoutRings(tubes, hi);
  for (size_t t = 0; t < tubes.size(); ++t) {
    if (tubes[t].owner == 15 && tubes[t].end_joint < 0) {
      std::vector<int>& sizes = layout.ring_sizes[t];
      sizes[sizes.size() / 2] += kSuprBodyVertices - layout.total;
      layout.total = kSuprBodyVertices;
    }
  }
  return layout;
}

double SmoothStep(double x) {
  x = std::clamp(x, 0.0, 1.0);
  return x * x * (3.0 - 2.0 * x);
}

// Triangles between two rings of any sizes (a zipper over the ring angles).
void ZipRings(int a0, int na, int b0, int nb, std::vector<Eigen::Vector3i>& faces) {
  int i = 0, k = 0;
  while (i < na || k < nb) {
    const bool advance_a = k == nb || (i < na && (i + 1.0) / na < (k + 1.0) / nb);
    if (advance_a) {
      faces.emplace_back(a0 + i % na, a0 + (i + 1) % na, b0 + k % nb);
      ++i;
    } else {
      faces.emplace_back(a0 + i % na, b0 + (k + 1) % nb, b0 + k % nb);
      ++k;
    }
  }
}

// Per-vertex data the shape directions need besides the position.
struct VertexInfo {
  Vector3d axis_point;  // the point of the tube's axis the vertex's ring is centred on
};

void BuildGeometry(const std::vector<Tube>& tubes, const RingLayout& layout, SuprModel& model,
                   std::vector<VertexInfo>& info, std::vector<std::vector<std::pair<int, int>>>& joint_rings) {
  model.v_template.resize(kSuprBodyVertices, 3);
  model.weights = Eigen::MatrixXd::Zero(kSuprBodyVertices, kSuprBodyJoints);
  info.resize(kSuprBodyVertices);
  joint_rings.assign(kSuprBodyJoints, {});
  std::vector<Eigen::Vector3i> faces;
  int v = 0;
  for (size_t ti = 0; ti < tubes.size(); ++ti) {
    const Tube& tube = tubes[ti];
    const Vector3d axis = (tube.end - tube.start).normalized();
    const Vector3d ref = std::abs(axis.x()) > 0.8 ? Vector3d::UnitZ() : Vector3d::UnitX();
    const Vector3d u = (ref - ref.dot(axis) * axis).normalized();
    const Vector3d w = axis.cross(u);
    const std::vector<int>& sizes = layout.ring_sizes[ti];
    const int rings = static_cast<int>(sizes.size());
    int previous = -1;
    for (int r = 0; r < rings; ++r) {
      const double t = r / (rings - 1.0);
      const double radius = tube.radius_start + t * (tube.radius_end - tube.radius_start);
      const Vector3d centre = tube.start + t * (tube.end - tube.start);
      const double blend_start = tube.blend_start >= 0 ? kMaxBlend * SmoothStep(1.0 - t / kBlendLength) : 0.0;
      const double blend_end = tube.blend_end >= 0 ? kMaxBlend * SmoothStep((t - 1.0) / kBlendLength + 1.0) : 0.0;
      const int first = v;
      for (int i = 0; i < sizes[r]; ++i, ++v) {
        const double phi = 2.0 * M_PI * (i + 0.5 * (r % 2)) / sizes[r];
        const Vector3d offset = radius * (std::sqrt(tube.aspect) * std::cos(phi) * u +
                                          std::sin(phi) / std::sqrt(tube.aspect) * w);
        model.v_template.row(v) = (centre + offset).transpose();
        info[v].axis_point = centre;
        if (tube.blend_start >= 0) model.weights(v, tube.blend_start) += blend_start;
        if (tube.blend_end >= 0) model.weights(v, tube.blend_end) += blend_end;
        model.weights(v, tube.owner) += 1.0 - blend_start - blend_end;
      }
      if (r == 0) joint_rings[tube.start_joint].emplace_back(first, sizes[r]);
      if (r == rings - 1 && tube.end_joint >= 0) joint_rings[tube.end_joint].emplace_back(first, sizes[r]);
      if (previous >= 0) ZipRings(previous, sizes[r - 1], first, sizes[r], faces);
      previous = first;
    }
  }
  model.faces.resize(static_cast<int>(faces.size()), 3);
  for (size_t f = 0; f < faces.size(); ++f) model.faces.row(f) = faces[f].transpose();
}

// Joint j = mean of the vertices of the rings centred on it (each ring is symmetric about
// its centre, so this is exactly the rest joint for every shape that keeps rings centred).
void BuildRegressor(const std::vector<std::vector<std::pair<int, int>>>& joint_rings, SuprModel& model) {
  model.j_regressor = Eigen::MatrixXd::Zero(3 * kSuprBodyJoints, 3 * kSuprBodyVertices + 1);
  for (int j = 0; j < kSuprBodyJoints; ++j) {
    int count = 0;
    for (const auto& [first, size] : joint_rings[j]) count += size;
    if (count == 0) throw NumericalError(fmt::format("test body: joint {} has no ring", j));
    for (const auto& [first, size] : joint_rings[j]) {
      for (int v = first; v < first + size; ++v) {
        for (int a = 0; a < 3; ++a) model.j_regressor(3 * j + a, 3 * v + a) = 1.0 / count;
      }
    }
  }
}

// SUPR eq. 3: the corrective of joint j acts on the vertices within a radius of j (A_j) and
// is driven by the quaternion features of j's neighbours. Offsets fall off with distance.
void BuildPosedirs(const std::vector<JointSpec>& joints, const SuprTestBodyOptions& options,
                   SuprModel& model) {
  std::mt19937 rng(options.seed);
  auto uniform = [&]() { return rng() / 4294967296.0 * 2.0 - 1.0; };
  model.posedirs = Eigen::MatrixXd::Zero(3 * kSuprBodyVertices, 4 * kSuprBodyJoints);
  for (int j = 1; j < kSuprBodyJoints; ++j) {
    std::vector<int> drivers = {j};
    if (joints[j].parent > 0) drivers.push_back(joints[j].parent);
    for (int c = 1; c < kSuprBodyJoints; ++c) {
      if (joints[c].parent == j) drivers.push_back(c);
    }
    // A_j: within 0.6 bone lengths of the joint, plus the body's thickness there.
    const double bone = (joints[j].position - joints[joints[j].parent].position).norm();
    const double radius = std::clamp(0.6 * bone, 0.015, 0.12) + joints[j].radius_end;
    for (int v = 0; v < kSuprBodyVertices; ++v) {
      const double d = (model.v_template.row(v).transpose() - joints[j].position).norm();
      if (d >= radius) continue;
      const double falloff = (1.0 - d / radius) * (1.0 - d / radius);
      for (int k : drivers) {
        for (int e = 0; e < 12; ++e) {
          model.posedirs(3 * v + e / 4, 4 * k + e % 4) +=
              options.corrective_scale_m * falloff * uniform();
        }
      }
    }
  }
}

// Shape directions for unit-variance coefficients (displacements in metres).
void BuildShapedirs(const std::vector<VertexInfo>& info, const SuprTestBodyOptions& options,
                    SuprModel& model) {
  const int nb = options.num_shape_coeffs;
  model.shapedirs = Eigen::MatrixXd::Zero(3 * kSuprBodyVertices, nb);
  std::mt19937 rng(options.seed + 1000);
  auto uniform = [&]() { return rng() / 4294967296.0 * 2.0 - 1.0; };
  std::vector<Vector3d> wave(3 * nb), phase(nb);
  for (int b = 0; b < nb; ++b) {
    for (int a = 0; a < 3; ++a) wave[3 * b + a] = (3.0 + 5.0 * std::abs(uniform())) *
                                                   Vector3d(uniform(), uniform(), uniform()).normalized();
    phase[b] = Vector3d(uniform(), uniform(), uniform()) * M_PI;
  }
  for (int v = 0; v < kSuprBodyVertices; ++v) {
    const Vector3d p = model.v_template.row(v).transpose();
    const double foot = std::abs(p.x()) > 0.05 ? SmoothStep((0.16 - p.y()) / 0.08) : 0.0;
    const double foot_centre_x = p.x() > 0 ? 0.115 : -0.115;
    const double leg = std::clamp((0.88 - p.y()) / 0.38, 0.0, 1.0);
    const double arm = std::clamp((std::abs(p.x()) - 0.18) / 0.52, 0.0, 1.0) * (p.y() > 1.3);
    for (int b = 0; b < nb; ++b) {
      Vector3d d = Vector3d::Zero();
      switch (b) {
        case 0: d = 0.025 * p; break;                                      // size
        case 1: d = 0.12 * (p - info[v].axis_point); break;                // girth
        case 2: d = Vector3d(0, -0.03 * leg, 0); break;                    // leg length
        case 3: d = Vector3d((p.x() > 0 ? 0.03 : -0.03) * arm, 0, 0); break;  // arm length
        case 4: d = Vector3d(0, 0, 0.012 * (p.z() + 0.02) / 0.1 * foot); break;  // foot length
        case 5: d = Vector3d(0.15 * (p.x() - foot_centre_x) * foot, 0, 0); break;  // foot width
        default:
          for (int a = 0; a < 3; ++a) d[a] = 0.004 * std::sin(wave[3 * b + a].dot(p) + phase[b][a]);
      }
      model.shapedirs.block<3, 1>(3 * v, b) = d;
    }
  }
}

}  // namespace

const std::vector<std::string>& SuprBodyJointNames() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> out;
    for (const JointSpec& j : BodyJoints()) out.push_back(j.name);
    return out;
  }();
  return names;
}

const std::vector<int>& SuprBodyJointParents() {
  static const std::vector<int> parents = [] {
    std::vector<int> out;
    for (const JointSpec& j : BodyJoints()) out.push_back(j.parent);
    return out;
  }();
  return parents;
}

SuprModel MakeSuprTestBody(const SuprTestBodyOptions& options) {
  if (options.num_shape_coeffs < 0 || !(options.corrective_scale_m >= 0.0)) {
    throw InvalidArgument(fmt::format(
        "SuprTestBodyOptions: num_shape_coeffs = {} (must be >= 0), corrective_scale_m = {} "
        "(must be >= 0)", options.num_shape_coeffs, options.corrective_scale_m));
  }
  const std::vector<JointSpec> joints = BodyJoints();
  const std::vector<Tube> tubes = BodyTubes(joints);
  const RingLayout layout = ExactLayout(tubes);
  SuprModel model;
  model.name = "footscan-test-body";
  for (const JointSpec& j : joints) {
    model.parents.push_back(j.parent);
    model.joint_names.push_back(j.name);
  }
  std::vector<VertexInfo> info;
  std::vector<std::vector<std::pair<int, int>>> joint_rings;  // (first vertex, size)
  BuildGeometry(tubes, layout, model, info, joint_rings);
  BuildRegressor(joint_rings, model);
  BuildPosedirs(joints, options, model);
  BuildShapedirs(info, options, model);
  return model;
}

}  // namespace footscan
