// Foot measurements on shapes with closed-form answers (a box, an ellipsoid, both turned and
// moved on the ground) and on the model's template with known parameters.
#include "fitting/foot_measurements.h"

#include "core/error.h"
#include "fitting/foot_template.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

namespace footscan {
namespace {

constexpr double kPi = std::numbers::pi;

struct Mesh {
  VertexMatrix vertices;
  FaceMatrix faces;
};

// Axis-aligned box [0, l] x [-w/2, w/2] x [0, h] as six independent grids of about 5 mm cells.
Mesh Box(double l, double w, double h) {
  std::vector<Eigen::Vector3d> points;
  std::vector<Eigen::Vector3i> faces;
  const Eigen::Vector3d size(l, w, h), low(0, -w / 2, 0);
  for (int axis = 0; axis < 3; ++axis) {
    const int u = (axis + 1) % 3, v = (axis + 2) % 3;
    const int nu = std::max(2, static_cast<int>(size(u) / 0.005)),
              nv = std::max(2, static_cast<int>(size(v) / 0.005));
    for (const double side : {0.0, 1.0}) {
      const int base = static_cast<int>(points.size());
      for (int i = 0; i <= nu; ++i) {
        for (int j = 0; j <= nv; ++j) {
          Eigen::Vector3d p = low;
          p(axis) += side * size(axis);
          p(u) += size(u) * i / nu;
          p(v) += size(v) * j / nv;
          points.push_back(p);
        }
      }
      for (int i = 0; i < nu; ++i) {
        for (int j = 0; j < nv; ++j) {
          const int a = base + i * (nv + 1) + j, b = a + nv + 1;
          faces.emplace_back(a, b, a + 1);
          faces.emplace_back(b, b + 1, a + 1);
        }
      }
    }
  }
  Mesh mesh{VertexMatrix(points.size(), 3), FaceMatrix(faces.size(), 3)};
  for (size_t i = 0; i < points.size(); ++i) mesh.vertices.row(i) = points[i].transpose();
  for (size_t i = 0; i < faces.size(); ++i) mesh.faces.row(i) = faces[i].transpose();
  return mesh;
}

// Ellipsoid with semi-axes a (x), b (y), c (z), centred at (0, 0, c): it touches z = 0.
Mesh Ellipsoid(double a, double b, double c, int rings = 240, int segments = 240) {
  Mesh mesh;
  mesh.vertices.resize(2 + (rings - 1) * segments, 3);
  mesh.vertices.row(0) << -a, 0, c;
  for (int i = 1; i < rings; ++i) {
    const double theta = kPi * i / rings;
    for (int j = 0; j < segments; ++j) {
      const double phi = 2 * kPi * j / segments;
      mesh.vertices.row(1 + (i - 1) * segments + j) << -a * std::cos(theta),
          b * std::sin(theta) * std::cos(phi), c + c * std::sin(theta) * std::sin(phi);
    }
  }
  const int last = static_cast<int>(mesh.vertices.rows()) - 1;
  mesh.vertices.row(last) << a, 0, c;
  std::vector<Eigen::Vector3i> faces;
  for (int j = 0; j < segments; ++j) {
    const int j1 = (j + 1) % segments;
    faces.emplace_back(0, 1 + j1, 1 + j);
    faces.emplace_back(last, 1 + (rings - 2) * segments + j, 1 + (rings - 2) * segments + j1);
    for (int i = 1; i + 1 < rings; ++i) {
      const int r0 = 1 + (i - 1) * segments, r1 = r0 + segments;
      faces.emplace_back(r0 + j, r0 + j1, r1 + j);
      faces.emplace_back(r0 + j1, r1 + j1, r1 + j);
    }
  }
  mesh.faces.resize(faces.size(), 3);
  for (size_t i = 0; i < faces.size(); ++i) mesh.faces.row(i) = faces[i].transpose();
  return mesh;
}

// Ramanujan's approximation of an ellipse's perimeter (error ~1e-10 relative here).
double EllipsePerimeter(double a, double b) {
  return kPi * (3 * (a + b) - std::sqrt((3 * a + b) * (a + 3 * b)));
}

// Rotates about z by `angle` and moves on the ground by (dx, dy).
void Place(Mesh& mesh, double angle, double dx, double dy) {
  const Eigen::Matrix3d r = Eigen::AngleAxisd(angle, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  mesh.vertices = (mesh.vertices * r.transpose()).rowwise() + Eigen::RowVector3d(dx, dy, 0);
}

TEST(FootMeasurements, BoxGivesItsSides) {
  const double l = 0.26, w = 0.10, h = 0.06;
  Mesh box = Box(l, w, h);
  Place(box, 0.5, 0.03, -0.2);
  const FootMeasurements m = MeasureFoot(box.vertices, box.faces);
  constexpr double kTol = 1e-6;  // exact up to rounding: the box's faces are planar
  EXPECT_NEAR(m.foot_length_m, l, kTol);
  EXPECT_NEAR(m.ball_width_m, w, kTol);
  EXPECT_NEAR(m.heel_width_m, w, kTol);
  EXPECT_NEAR(m.ball_girth_m, 2 * (w + h), kTol);
  EXPECT_NEAR(m.instep_girth_m, 2 * (w + h), kTol);
  EXPECT_NEAR(m.arch_height_m, h, kTol);
  // MT ties span the whole forefoot region (55-85 %): their centroid is at 70 %.
  EXPECT_NEAR(m.truncated_length_m, 0.70 * l, 0.003);
  EXPECT_NEAR(m.arch_height_index, h / m.truncated_length_m, 1e-12);
  EXPECT_NEAR(std::abs(m.axis_direction.dot(Eigen::Vector3d(std::cos(0.5), std::sin(0.5), 0))), 1.0,
              1e-9);
}

TEST(FootMeasurements, EllipsoidMatchesClosedForms) {
  const double a = 0.13, b = 0.045, c = 0.035;
  Mesh ellipsoid = Ellipsoid(a, b, c);
  Place(ellipsoid, -1.1, -0.05, 0.02);
  const FootMeasurements m = MeasureFoot(ellipsoid.vertices, ellipsoid.faces);
  constexpr double kTol = 2e-4;  // 0.2 mm: the 240 x 240 polygonal approximation
  EXPECT_NEAR(m.foot_length_m, 2 * a, 1e-9);
  // Widest forefoot point at the start of the region, x = -a + 0.55 (2a) = 0.1 a.
  EXPECT_NEAR(m.ball_width_m, 2 * b * std::sqrt(1 - 0.01), kTol);
  // Heel section at 16 %: x = -0.68 a, an ellipse scaled by sqrt(1 - 0.68^2); its widest
  // point (z = c) lies under the 15 % height limit (0.039 m).
  EXPECT_NEAR(m.heel_width_m, 2 * b * std::sqrt(1 - 0.68 * 0.68), kTol);
  // Instep at 50 %: the central ellipse b x c; arch height is its top, 2c.
  EXPECT_NEAR(m.instep_girth_m, EllipsePerimeter(b, c), kTol);
  EXPECT_NEAR(m.arch_height_m, 2 * c, kTol);
  // Ball girth: the section at MT's station along the axis.
  const double x_mt = (m.medial_ball_point - m.heel_point).dot(m.axis_direction) - a;
  const double k = std::sqrt(1 - x_mt * x_mt / (a * a));
  EXPECT_NEAR(m.ball_girth_m, EllipsePerimeter(b * k, c * k), kTol);
  EXPECT_NEAR(m.truncated_length_m, x_mt + a, 1e-9);
}

TEST(FootMeasurements, TemplateMatchesItsParameters) {
  for (const double length : {0.23, 0.26, 0.29}) {
    FootShapeParams params;
    params.length_m = length;
    const FootTemplate foot = BuildFootTemplate(params);
    const FootMeasurements m = MeasureFoot(FootModelToWorld(foot.vertices), foot.faces);
    // The footprint axis is within ~1.5 deg of the model's heel-to-second-toe axis.
    EXPECT_NEAR(m.foot_length_m, length, 0.002);
    EXPECT_NEAR(m.ball_width_m, params.ball_width_ratio * length, 0.004);
    EXPECT_NEAR(m.heel_width_m, params.heel_width_ratio * length, 0.004);
    EXPECT_NEAR(m.arch_height_m, params.instep_height_ratio * length, 0.004);
    // Adult feet: ball girth about 0.9 and AHI about 0.34 (Williams & McClay 2000).
    EXPECT_NEAR(m.ball_girth_m / length, 0.9, 0.05);
    EXPECT_NEAR(m.arch_height_index, 0.35, 0.03);
    // The heel is under the leg: the axis points from the heel (model z = 0) to the toes (+x).
    EXPECT_GT(m.axis_direction.x(), 0.99);
    // Right foot: the big toe side (MT) is medial, +y in the world (model +x).
    EXPECT_GT(m.medial_ball_point.y(), m.lateral_ball_point.y());
  }
  // The left foot's medial side is -y: MT and MF swap.
  FootMeasurementOptions left;
  left.side = FootSide::kLeft;
  const FootTemplate foot = BuildFootTemplate();
  const FootMeasurements m = MeasureFoot(FootModelToWorld(foot.vertices), foot.faces, left);
  EXPECT_LT(m.medial_ball_point.y(), m.lateral_ball_point.y());
}

// A heel lifted off the glass (the foot pitched heel-up about the toes) is still measured
// across the heel: the low part of the heel section is taken from the section's own bottom.
TEST(FootMeasurements, LiftedHeelKeepsItsWidth) {
  const FootTemplate foot = BuildFootTemplate(FootShapeParams());
  const VertexMatrix standing = FootModelToWorld(foot.vertices);
  const FootMeasurements flat = MeasureFoot(standing, foot.faces);
  const double pitch = 0.3;  // radians, heel up (17 degrees, a heel raise)
  const Eigen::Matrix3d heel_up = Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()).toRotationMatrix();
  VertexMatrix lifted = (standing * heel_up.transpose()).eval();
  lifted.col(2).array() -= lifted.col(2).minCoeff();
  const FootMeasurements m = MeasureFoot(lifted, foot.faces);
  EXPECT_NEAR(m.heel_width_m, flat.heel_width_m, 0.004);
}

TEST(FootMeasurements, JsonHasEveryMeasurement) {
  const Mesh box = Box(0.25, 0.1, 0.05);
  const FootMeasurements m = MeasureFoot(box.vertices, box.faces);
  const nlohmann::json json = m.ToJson();
  EXPECT_EQ(json["format_version"], 1);
  EXPECT_NEAR(json["foot_length_m"].get<double>(), 0.25, 1e-9);
  EXPECT_EQ(json["axis_direction"].size(), 3u);
  const std::string table = m.Table();
  EXPECT_NE(table.find("foot length"), std::string::npos);
  EXPECT_NE(table.find("250.0 mm"), std::string::npos) << table;
}

TEST(FootMeasurements, RejectsMeshesOffTheGroundAndBadOptions) {
  Mesh box = Box(0.25, 0.1, 0.05);
  box.vertices.col(2).array() += 0.02;
  EXPECT_THROW(MeasureFoot(box.vertices, box.faces), InvalidArgument);
  EXPECT_THROW(MeasureFoot(VertexMatrix::Zero(2, 3), FaceMatrix::Zero(0, 3)), InvalidArgument);
  FootMeasurementOptions options;
  options.ball_begin = 0.9;
  const Mesh ok = Box(0.25, 0.1, 0.05);
  EXPECT_THROW(MeasureFoot(ok.vertices, ok.faces, options), InvalidArgument);
}

}  // namespace
}  // namespace footscan
