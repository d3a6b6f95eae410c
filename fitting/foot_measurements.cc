#include "fitting/foot_measurements.h"

#include "core/error.h"
#include "core/options.h"
#include "fitting/supr_model.h"

#include <Eigen/Eigenvalues>
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <vector>

namespace footscan {
namespace {

using Point2 = Eigen::Vector2d;

double Cross(const Point2& o, const Point2& a, const Point2& b) {
  return (a.x() - o.x()) * (b.y() - o.y()) - (a.y() - o.y()) * (b.x() - o.x());
}

// Andrew's monotone chain; counter-clockwise, no repeated first point.
std::vector<Point2> ConvexHull(std::vector<Point2> points) {
  std::sort(points.begin(), points.end(), [](const Point2& a, const Point2& b) {
    return a.x() < b.x() || (a.x() == b.x() && a.y() < b.y());
  });
  if (points.size() < 3) return points;
  std::vector<Point2> hull(2 * points.size());
  size_t k = 0;
  for (size_t i = 0; i < points.size(); ++i) {
    while (k >= 2 && Cross(hull[k - 2], hull[k - 1], points[i]) <= 0) --k;
    hull[k++] = points[i];
  }
  for (size_t i = points.size() - 1, lower = k + 1; i > 0; --i) {
    while (k >= lower && Cross(hull[k - 2], hull[k - 1], points[i - 1]) <= 0) --k;
    hull[k++] = points[i - 1];
  }
  hull.resize(k - 1);
  return hull;
}

double Perimeter(const std::vector<Point2>& polygon) {
  double length = 0;
  for (size_t i = 0; i < polygon.size(); ++i) {
    length += (polygon[(i + 1) % polygon.size()] - polygon[i]).norm();
  }
  return length;
}

// Principal direction of a polygon's area (second moments about its centroid, Green's
// theorem), unit. Also returns the centroid.
Point2 PrincipalAxis(const std::vector<Point2>& polygon, Point2& centroid) {
  double area = 0, cx = 0, cy = 0;
  for (size_t i = 0; i < polygon.size(); ++i) {
    const Point2& a = polygon[i];
    const Point2& b = polygon[(i + 1) % polygon.size()];
    const double w = a.x() * b.y() - b.x() * a.y();
    area += w / 2;
    cx += (a.x() + b.x()) * w / 6;
    cy += (a.y() + b.y()) * w / 6;
  }
  centroid = Point2(cx / area, cy / area);
  double ixx = 0, iyy = 0, ixy = 0;  // about the centroid
  for (size_t i = 0; i < polygon.size(); ++i) {
    const Point2 a = polygon[i] - centroid;
    const Point2 b = polygon[(i + 1) % polygon.size()] - centroid;
    const double w = a.x() * b.y() - b.x() * a.y();
    ixx += (a.x() * a.x() + a.x() * b.x() + b.x() * b.x()) * w / 12;
    iyy += (a.y() * a.y() + a.y() * b.y() + b.y() * b.y()) * w / 12;
    ixy += (a.x() * b.y() + 2 * a.x() * a.y() + 2 * b.x() * b.y() + b.x() * a.y()) * w / 24;
  }
  Eigen::Matrix2d moments;
  moments << ixx, ixy, ixy, iyy;
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> solver(moments);
  return solver.eigenvectors().col(1).normalized();
}

// Section of the mesh by the vertical plane through `origin` with horizontal unit normal
// `normal`: the intersection points as (coordinate along z x normal, z).
std::vector<Point2> VerticalSection(const VertexMatrix& vertices, const FaceMatrix& faces,
                                    const Eigen::Vector3d& origin, const Eigen::Vector3d& normal) {
  const Eigen::Vector3d across = Eigen::Vector3d::UnitZ().cross(normal).normalized();
  std::vector<Point2> points;
  for (Eigen::Index f = 0; f < faces.rows(); ++f) {
    std::array<Eigen::Vector3d, 3> p;
    std::array<double, 3> d{};
    for (int k = 0; k < 3; ++k) {
      p[k] = vertices.row(faces(f, k)).transpose();
      d[k] = (p[k] - origin).dot(normal);
    }
    for (int k = 0; k < 3; ++k) {
      const int n = (k + 1) % 3;
      if ((d[k] < 0) == (d[n] < 0)) continue;
      const Eigen::Vector3d x = p[k] + (p[n] - p[k]) * (d[k] / (d[k] - d[n]));
      points.emplace_back((x - origin).dot(across), x.z());
    }
  }
  return points;
}

}  // namespace

void FootMeasurementOptions::Check() const {
  OptionChecker check("FootMeasurementOptions");
  check.InRange("heel_station", heel_station, 0.01, 0.49);
  check.InRange("heel_max_height", heel_max_height, 0.01, 1.0);
  check.InRange("instep_station", instep_station, 0.01, 0.99);
  check.That("ball_begin", ball_begin, ball_begin > 0 && ball_begin < ball_end,
             "must be in (0, ball_end)");
  check.That("ball_end", ball_end, ball_end < 1, "must be < 1");
  check.Greater("tie_tolerance_m", tie_tolerance_m, 0.0);
}

VertexMatrix FootModelToWorld(const VertexMatrix& model_vertices) {
  VertexMatrix world = model_vertices * WorldFromModelRotation().transpose();
  if (world.rows() > 0) world.col(2).array() -= world.col(2).minCoeff();
  return world;
}

FootMeasurements MeasureFoot(const VertexMatrix& vertices, const FaceMatrix& faces,
                             const FootMeasurementOptions& options) {
  options.Check();
  if (vertices.rows() < 4 || faces.rows() < 4) {
    throw InvalidArgument(fmt::format("MeasureFoot: {} vertices and {} faces: need a mesh",
                                      vertices.rows(), faces.rows()));
  }
  const double lowest = vertices.col(2).minCoeff();
  if (std::abs(lowest) > 0.005) {
    throw InvalidArgument(fmt::format(
        "MeasureFoot: the lowest point is at z = {:.4f} m; the foot must stand on z = 0 "
        "(world frame, z up; models: FootModelToWorld)",
        lowest));
  }
  // Foot axis: principal axis of the footprint hull, heel at the end under the leg.
  std::vector<Point2> projected;
  for (Eigen::Index v = 0; v < vertices.rows(); ++v)
    projected.emplace_back(vertices(v, 0), vertices(v, 1));
  Point2 centroid;
  Point2 axis = PrincipalAxis(ConvexHull(projected), centroid);
  const double top = vertices.col(2).maxCoeff();
  Point2 high = Point2::Zero();
  int num_high = 0;
  for (Eigen::Index v = 0; v < vertices.rows(); ++v) {
    if (vertices(v, 2) > 0.6 * top) high += projected[v], ++num_high;
  }
  if (num_high > 0 && (high / num_high - centroid).dot(axis) > 0) axis = -axis;
  const Eigen::Vector3d along(axis.x(), axis.y(), 0);
  Eigen::Vector3d medial = Eigen::Vector3d::UnitZ().cross(along);  // left of the axis
  if (options.side == FootSide::kLeft) medial = -medial;

  FootMeasurements m;
  m.axis_direction = along;
  Eigen::VectorXd s = vertices * along, t = vertices * medial;
  Eigen::Index heel = 0, toe = 0;
  const double s_min = s.minCoeff(&heel), s_max = s.maxCoeff(&toe);
  const double length = s_max - s_min;
  m.foot_length_m = length;
  m.heel_point = vertices.row(heel).transpose();
  m.heel_point.z() = 0;

  // MT / MF: the medial- and lateral-most forefoot points (centroids of near-ties).
  double extreme_t[2] = {-1e300, -1e300};  // max medial, max lateral (as -t)
  const auto extreme = [&](double sign) {
    double& best = extreme_t[sign > 0 ? 0 : 1];
    for (Eigen::Index v = 0; v < vertices.rows(); ++v) {
      const double u = (s(v) - s_min) / length;
      if (u >= options.ball_begin && u <= options.ball_end) best = std::max(best, sign * t(v));
    }
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    int count = 0;
    for (Eigen::Index v = 0; v < vertices.rows(); ++v) {
      const double u = (s(v) - s_min) / length;
      if (u >= options.ball_begin && u <= options.ball_end &&
          sign * t(v) >= best - options.tie_tolerance_m) {
        sum += vertices.row(v).transpose(), ++count;
      }
    }
    if (count == 0) throw NumericalError("MeasureFoot: no vertex in the forefoot region");
    return Eigen::Vector3d(sum / count);
  };
  m.medial_ball_point = extreme(1);
  m.lateral_ball_point = extreme(-1);
  m.ball_width_m = extreme_t[0] + extreme_t[1];
  m.truncated_length_m = m.medial_ball_point.dot(along) - s_min;

  const auto section = [&](const Eigen::Vector3d& origin, const Eigen::Vector3d& normal,
                           const char* what) {
    std::vector<Point2> points = VerticalSection(vertices, faces, origin, normal);
    if (points.size() < 3) {
      throw NumericalError(
          fmt::format("MeasureFoot: the {} section is empty; is the mesh a "
                      "foot on z = 0 with its axis along the footprint?",
                      what));
    }
    return points;
  };
  // Heel width: breadth of the low part of the section at heel_station, heights taken from
  // the section's lowest point so that a lifted heel (plantar flexion, heel raise) is still
  // measured across the heel and not reported as zero.
  const Eigen::Vector3d heel_origin = m.heel_point + options.heel_station * length * along;
  const std::vector<Point2> heel_section = section(heel_origin, along, "heel");
  double heel_bottom = 1e300;
  for (const Point2& p : heel_section) heel_bottom = std::min(heel_bottom, p.y());
  double low = 1e300, high_t = -1e300;
  for (const Point2& p : heel_section) {
    if (p.y() - heel_bottom > options.heel_max_height * length) continue;
    low = std::min(low, p.x());
    high_t = std::max(high_t, p.x());
  }
  m.heel_width_m = high_t > low ? high_t - low : 0.0;
  // Ball girth: vertical plane through MT and MF.
  Eigen::Vector3d ball_across = m.medial_ball_point - m.lateral_ball_point;
  ball_across.z() = 0;
  const Eigen::Vector3d ball_normal = Eigen::Vector3d::UnitZ().cross(ball_across).normalized();
  m.ball_girth_m = Perimeter(ConvexHull(section(m.medial_ball_point, ball_normal, "ball")));
  // Instep girth and arch height at instep_station.
  const std::vector<Point2> instep =
      section(m.heel_point + options.instep_station * length * along, along, "instep");
  m.instep_girth_m = Perimeter(ConvexHull(instep));
  m.arch_height_m =
      std::max_element(instep.begin(), instep.end(), [](const Point2& a, const Point2& b) {
        return a.y() < b.y();
      })->y();
  m.arch_height_index = m.truncated_length_m > 0 ? m.arch_height_m / m.truncated_length_m : 0;
  return m;
}

std::string FootMeasurements::Table() const {
  std::string table;
  const auto row = [&](const char* name, double value, const char* unit) {
    table += fmt::format("{:<22}{:>9.1f} {}\n", name, value, unit);
  };
  row("foot length", 1e3 * foot_length_m, "mm");
  row("ball width", 1e3 * ball_width_m, "mm");
  row("heel width", 1e3 * heel_width_m, "mm");
  row("ball girth", 1e3 * ball_girth_m, "mm");
  row("instep girth", 1e3 * instep_girth_m, "mm");
  row("arch height", 1e3 * arch_height_m, "mm");
  row("truncated foot length", 1e3 * truncated_length_m, "mm");
  table += fmt::format("{:<22}{:>9.3f}\n", "arch height index", arch_height_index);
  table += fmt::format("{:<22}heel ({:.1f}, {:.1f}) mm, direction ({:.3f}, {:.3f})\n", "foot axis",
                       1e3 * heel_point.x(), 1e3 * heel_point.y(), axis_direction.x(),
                       axis_direction.y());
  return table;
}

nlohmann::json FootMeasurements::ToJson() const {
  const auto vec = [](const Eigen::Vector3d& v) {
    return nlohmann::json::array({v.x(), v.y(), v.z()});
  };
  return {{"format_version", 1},
          {"foot_length_m", foot_length_m},
          {"ball_width_m", ball_width_m},
          {"heel_width_m", heel_width_m},
          {"ball_girth_m", ball_girth_m},
          {"instep_girth_m", instep_girth_m},
          {"arch_height_m", arch_height_m},
          {"truncated_length_m", truncated_length_m},
          {"arch_height_index", arch_height_index},
          {"heel_point", vec(heel_point)},
          {"axis_direction", vec(axis_direction)},
          {"medial_ball_point", vec(medial_ball_point)},
          {"lateral_ball_point", vec(lateral_ball_point)}};
}

}  // namespace footscan
