// Geometry of the foot template: a sweep of cross-section rings (see foot_template.h).
//
// Side view (model frame, z forward, y up), in units of the foot length L:
//
//        leg cut (15-ring, open)  y = 0.5
//          |    |
//  Achilles|    |  P = pivot, just in front of the ankle crease
//          |    | *_________ dorsum (instep 50 %, ball 70 %)
//   heel  (      elbow rings  \___________  web ring -> 5 toe tubes -> tips
//          \__________________________________/  sole (y = 0), medial arch lifted
//
// Leg rings are horizontal slices; elbow rings lie in half-planes through the pivot's x
// axis, turning from horizontal (behind P) to vertical (below P), so they never intersect
// however the heel is shaped; forward rings are vertical slices. Every ring but the web ring
// has 15 vertices; the 24-vertex web ring is split by four vertical "web" edges into the
// base loops of the five toes (8 vertices for the big toe, 6 for the others).
#include "fitting/foot_template.h"

#include "core/options.h"
#include "fitting/foot_template_internal.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <utility>

namespace footscan {
namespace foot_internal {
namespace {

using Table = std::vector<std::pair<double, double>>;
constexpr double kPi = std::numbers::pi;
constexpr int kRingSize = 15;
constexpr int kWebColumns = 12;
// Web columns that bound the toes: toe t spans columns [kToeColumns[t], kToeColumns[t+1]].
constexpr std::array<int, 6> kToeColumns = {0, 3, 5, 7, 9, 11};
// Share of the web breadth per toe, medial to lateral.
constexpr std::array<double, 5> kToeWidthShare = {0.28, 0.19, 0.18, 0.175, 0.175};
// Forward (vertical) ring stations as fractions of L, after the elbow's last ring at the pivot.
constexpr std::array<double, 4> kForwardStations = {0.47, 0.56, 0.64, 0.71};
// Elbow rings' angles about the pivot, degrees: 0 horizontal (leg), 90 vertical (foot).
constexpr std::array<double, 6> kElbowAnglesDeg = {0, 16, 32, 48, 66, 90};
constexpr double kWebStation = 0.785;  // medial end of the web line

double SmoothStep(double edge0, double edge1, double x) {
  const double t = std::clamp((x - edge0) / (edge1 - edge0), 0.0, 1.0);
  return t * t * (3 - 2 * t);
}

// Cubic Hermite interpolation through (u, value) pairs with finite-difference tangents
// (Catmull-Rom); clamped outside the table.
double Profile(const Table& table, double u) {
  if (u <= table.front().first) return table.front().second;
  if (u >= table.back().first) return table.back().second;
  size_t i = 0;
  while (table[i + 1].first < u) ++i;
  const auto slope = [&](size_t k) {
    const size_t a = k == 0 ? 0 : k - 1, b = std::min(k + 1, table.size() - 1);
    return (table[b].second - table[a].second) / (table[b].first - table[a].first);
  };
  const double h = table[i + 1].first - table[i].first, t = (u - table[i].first) / h;
  const double h00 = 2 * t * t * t - 3 * t * t + 1, h10 = t * t * t - 2 * t * t + t;
  const double h01 = -2 * t * t * t + 3 * t * t, h11 = t * t * t - t * t;
  return h00 * table[i].second + h10 * h * slope(i) + h01 * table[i + 1].second +
         h11 * h * slope(i + 1);
}

// One cross-section ring: points origin + r d + x e_x for r in [r_in, r_out] (d in the y-z
// plane), a superellipse in (r, x) whose widest point lies at widest_at of the way from r_in.
struct RingSpec {
  Eigen::Vector3d origin;
  Eigen::Vector3d direction;
  double r_in = 0, r_out = 0;
  double half_width_medial = 0, half_width_lateral = 0;
  double x_center = 0;
  double widest_at = 0.5;
  double exponent_in = 2.3, exponent_out = 2.3;
};

// Ring vertex at angle alpha: alpha = 0 on the r_in side (dorsal / anterior), pi/2 medial.
Eigen::Vector3d RingPoint(const RingSpec& ring, double alpha) {
  const double c = std::cos(alpha), s = std::sin(alpha);
  const double p = c < 0 ? ring.exponent_out : ring.exponent_in;
  const double radial = -std::copysign(std::pow(std::abs(c), 2.0 / p), c);  // -1 at r_in
  const double across = std::copysign(std::pow(std::abs(s), 2.0 / p), s);   // +1 medial
  const double length = ring.r_out - ring.r_in;
  const double r = radial < 0
                       ? ring.r_in + ring.widest_at * length * (1 + radial)
                       : ring.r_in + length * (ring.widest_at + (1 - ring.widest_at) * radial);
  const double x =
      ring.x_center + across * (across > 0 ? ring.half_width_medial : ring.half_width_lateral);
  return ring.origin + r * ring.direction + Eigen::Vector3d(x, 0, 0);
}

// Distance from the pivot (z, y) along direction (dz, dy) to the closed heel contour.
double RayToContour(const std::vector<Eigen::Vector2d>& contour, const Eigen::Vector2d& pivot,
                    const Eigen::Vector2d& direction) {
  double best = -1;
  for (size_t i = 0; i + 1 < contour.size(); ++i) {
    const Eigen::Vector2d a = contour[i] - pivot, e = contour[i + 1] - contour[i];
    const double det = direction.x() * (-e.y()) - direction.y() * (-e.x());
    if (std::abs(det) < 1e-15) continue;
    const double t = (a.x() * (-e.y()) - a.y() * (-e.x())) / det;
    const double s = (direction.x() * a.y() - direction.y() * a.x()) / det;
    if (t > 0 && s >= 0 && s <= 1 && (best < 0 || t < best)) best = t;
  }
  return best;
}

// Dense polyline of the heel's side contour (z, y), from above the pivot down the Achilles
// line, around the heel and forward along the sole beyond the pivot.
std::vector<Eigen::Vector2d> HeelContour(const FootShapeParams& p, double pivot_y_ratio) {
  const double za = p.heel_protrusion_ratio;
  const std::vector<Eigen::Vector2d> control = {{za, pivot_y_ratio + 0.08},
                                                {za, pivot_y_ratio},
                                                {0.9 * za, 0.21},
                                                {0.5 * za, 0.155},
                                                {0.12 * za, 0.115},
                                                {0.0, 0.075},
                                                {0.005, 0.04},
                                                {0.028, 0.012},
                                                {0.075, 0.0},
                                                {0.2, 0.0},
                                                {0.6, 0.0}};
  std::vector<Eigen::Vector2d> contour;
  constexpr int kSamples = 16;
  for (size_t i = 0; i + 1 < control.size(); ++i) {
    const Eigen::Vector2d p0 = control[i == 0 ? 0 : i - 1], p1 = control[i], p2 = control[i + 1],
                          p3 = control[std::min(i + 2, control.size() - 1)];
    for (int k = 0; k < kSamples; ++k) {
      const double t = static_cast<double>(k) / kSamples;
      contour.push_back(0.5 * ((2 * p1) + (-p0 + p2) * t + (2 * p0 - 5 * p1 + 4 * p2 - p3) * t * t +
                               (-p0 + 3 * p1 - 3 * p2 + p3) * t * t * t));
    }
  }
  contour.push_back(control.back());
  for (auto& point : contour) point *= p.length_m;
  return contour;
}

// The anthropometric profiles along the foot, u = z / L.
struct FootProfiles {
  Table dorsum;        // dorsum height / L
  Table breadth;       // total section breadth / ball breadth
  Table medial_share;  // share of the breadth on the medial side of the axis
};

FootProfiles MakeProfiles(const FootShapeParams& p) {
  const double ih = p.instep_height_ratio, bh = p.ball_height_ratio;
  return {
      {{0.39, ih + 0.025}, {0.5, ih}, {0.61, 0.5 * (ih + bh) + 0.006}, {0.70, bh}, {0.785, 0.11}},
      {{0.39, 0.77},
       {0.46, 0.79},
       {0.535, 0.83},
       {0.605, 0.91},
       {0.665, 0.975},
       {0.72, 1.0},
       {0.785, 0.95}},
      {{0.39, 0.45}, {0.5, 0.40}, {0.62, 0.40}, {0.72, 0.41}, {0.785, 0.39}}};
}

// Builder of the vertex and face lists with the construction's bookkeeping.
class SweepBuilder {
 public:
  int AddVertex(const Eigen::Vector3d& point, const FootVertexInfo& info) {
    points_.push_back(point);
    info_.push_back(info);
    return static_cast<int>(points_.size()) - 1;
  }
  void AddFace(int a, int b, int c) { faces_.push_back({a, b, c}); }
  const Eigen::Vector3d& Point(int v) const { return points_[v]; }
  // Quads between two loops of equal size, same sense of rotation.
  void Band(const std::vector<int>& a, const std::vector<int>& b) {
    const size_t n = a.size();
    for (size_t k = 0; k < n; ++k) {
      const size_t k1 = (k + 1) % n;
      AddFace(a[k], a[k1], b[k]);
      AddFace(a[k1], b[k1], b[k]);
    }
  }
  // Triangles between loops of different sizes, merged by their nominal angles (increasing,
  // both starting near 0), so the result does not depend on the geometry.
  void Zipper(const std::vector<int>& a, const std::vector<double>& angle_a,
              const std::vector<int>& b, const std::vector<double>& angle_b) {
    const size_t na = a.size(), nb = b.size();
    size_t i = 0, j = 0;
    while (i < na || j < nb) {
      const double next_a = i + 1 < na ? angle_a[i + 1] : angle_a[0] + 2 * kPi;
      const double next_b = j + 1 < nb ? angle_b[j + 1] : angle_b[0] + 2 * kPi;
      if (j == nb || (i < na && next_a <= next_b)) {
        AddFace(a[i], a[(i + 1) % na], b[j % nb]);
        ++i;
      } else {
        AddFace(a[i % na], b[(j + 1) % nb], b[j]);
        ++j;
      }
    }
  }
  // Fan from a loop to one tip vertex.
  void Fan(const std::vector<int>& loop, int tip) {
    for (size_t k = 0; k < loop.size(); ++k) AddFace(loop[k], loop[(k + 1) % loop.size()], tip);
  }
  FootGeometry Finish() {
    FootGeometry geometry;
    geometry.vertices.resize(static_cast<Eigen::Index>(points_.size()), 3);
    for (size_t i = 0; i < points_.size(); ++i) geometry.vertices.row(i) = points_[i].transpose();
    geometry.faces.resize(static_cast<Eigen::Index>(faces_.size()), 3);
    for (size_t f = 0; f < faces_.size(); ++f) {
      geometry.faces.row(f) << faces_[f][0], faces_[f][1], faces_[f][2];
    }
    geometry.info = info_;
    return geometry;
  }

 private:
  std::vector<Eigen::Vector3d> points_;
  std::vector<FootVertexInfo> info_;
  std::vector<std::array<int, 3>> faces_;
};

std::vector<int> AddRing(SweepBuilder& builder, const RingSpec& ring, FootRegion region) {
  std::vector<int> loop;
  FootVertexInfo info;
  info.region = region;
  for (int k = 0; k < kRingSize; ++k) {
    loop.push_back(builder.AddVertex(RingPoint(ring, 2 * kPi * k / kRingSize), info));
  }
  return loop;
}

// Lifts the medial plantar surface of the body into the longitudinal arch.
void LiftArch(const FootShapeParams& p, const FootProfiles& profiles, FootGeometry& geometry) {
  const double length = p.length_m;
  for (Eigen::Index v = 0; v < geometry.vertices.rows(); ++v) {
    if (geometry.info[v].region != FootRegion::kBody) continue;
    const double u = geometry.vertices(v, 2) / length;
    const double bump = SmoothStep(0.17, 0.42, u) * (1 - SmoothStep(0.42, 0.70, u));
    const double half_medial = Profile(profiles.breadth, u) * Profile(profiles.medial_share, u) *
                               p.ball_width_ratio * length;
    const double medial = SmoothStep(-0.15, 0.85, geometry.vertices(v, 0) / half_medial);
    const double low = 1 - SmoothStep(0.0, 0.16 * length, geometry.vertices(v, 1));
    geometry.vertices(v, 1) += p.arch_height_ratio * length * bump * medial * low;
  }
}

std::vector<double> NominalRingAngles() {
  std::vector<double> angles;
  for (int k = 0; k < kRingSize; ++k) angles.push_back(2 * kPi * k / kRingSize);
  return angles;
}

// The web ring: top row p and bottom row q of columns medial (0) to lateral (11).
struct WebRing {
  std::array<int, kWebColumns> top{}, bottom{};
  std::vector<int> loop;       // p0, q0..q11, p11..p1 rotated to start at the smallest angle
  std::vector<double> angles;  // nominal, increasing
  std::array<double, 5> toe_center_x{};
};

FootVertexInfo WebColumnInfo(int c) {
  FootVertexInfo info;
  info.region = FootRegion::kWeb;
  int toe = 0;
  while (toe < 4 && c >= kToeColumns[toe + 1]) ++toe;
  const bool gap = c > 0 && c < kWebColumns - 1 &&
                   std::find(kToeColumns.begin(), kToeColumns.end(), c) != kToeColumns.end();
  if (gap) {
    info.toe_share[toe - 1] = 0.5;
    info.toe_share[toe] = 0.5;
  } else {
    info.toe_share[c == kWebColumns - 1 ? 4 : toe] = 1.0;
  }
  return info;
}

WebRing AddWebRing(const FootShapeParams& p, const FootProfiles& profiles, SweepBuilder& builder) {
  const double length = p.length_m, u = kWebStation;
  const double breadth = Profile(profiles.breadth, u) * p.ball_width_ratio * length;
  const double x_medial = Profile(profiles.medial_share, u) * breadth - p.foot_curve_ratio * length;
  std::array<double, 6> boundary{};
  double cumulative = 0;
  for (int t = 0; t <= 5; ++t) {
    boundary[t] = x_medial - cumulative * breadth;
    if (t < 5) cumulative += kToeWidthShare[t];
  }
  WebRing web;
  std::array<double, kWebColumns> column_x{};
  for (int t = 0; t < 5; ++t) {
    web.toe_center_x[t] = 0.5 * (boundary[t] + boundary[t + 1]);
    const int c0 = kToeColumns[t], c1 = kToeColumns[t + 1];
    for (int c = c0; c <= c1; ++c) {
      column_x[c] = boundary[t] + (boundary[t + 1] - boundary[t]) * (c - c0) / (c1 - c0);
    }
  }
  const double obliquity = 0.8 * p.ball_obliquity_ratio * length;
  for (int c = 0; c < kWebColumns; ++c) {
    const FootVertexInfo info = WebColumnInfo(c);
    const double lateral = (x_medial - column_x[c]) / breadth;  // 0 medial .. 1 lateral
    const bool edge = c == 0 || c == kWebColumns - 1;
    const bool gap =
        !edge && std::find(kToeColumns.begin(), kToeColumns.end(), c) != kToeColumns.end();
    double y_top = length * (0.118 - 0.038 * lateral) * std::sqrt(p.toe_thickness_scale);
    double y_bottom = 0.012 * length;
    if (gap) {
      y_top *= 0.86;
      y_bottom += 0.008 * length;
    }
    if (edge) {
      y_top *= 0.78;
      y_bottom += 0.012 * length;
    }
    const double z = u * length - obliquity * lateral;
    web.top[c] = builder.AddVertex(Eigen::Vector3d(column_x[c], y_top, z), info);
    web.bottom[c] = builder.AddVertex(Eigen::Vector3d(column_x[c], y_bottom, z), info);
  }
  // The loop in the rings' sense (angle 0 dorsal, pi/2 medial), with nominal angles.
  const double delta = 0.25, span = kPi - 2 * delta;
  std::vector<std::pair<double, int>> entries;
  entries.push_back({0.5 * kPi - delta, web.top[0]});
  for (int c = 0; c < kWebColumns; ++c) {
    entries.push_back({0.5 * kPi + delta + span * c / (kWebColumns - 1), web.bottom[c]});
  }
  for (int c = kWebColumns - 1; c >= 1; --c) {
    const double a = 1.5 * kPi + delta + span * (kWebColumns - 1 - c) / (kWebColumns - 1);
    entries.push_back({std::fmod(a, 2 * kPi), web.top[c]});
  }
  std::sort(entries.begin(), entries.end());
  for (const auto& [angle, vertex] : entries) {
    web.angles.push_back(angle);
    web.loop.push_back(vertex);
  }
  return web;
}

// Axis of one toe: from the centre of its base loop forward to the tip, curling down to the
// ground (lesser toes more than the big toe).
struct ToeAxis {
  Eigen::Vector3d base = Eigen::Vector3d::Zero();
  double half_width = 0, half_height = 0;  // of the base loop
  double free_length = 0, lateral_slope = 0, curl = 0, thickness = 1;

  double RadiusX(double f) const { return half_width * (1 - 0.12 * f) * thickness; }
  double RadiusY(double f) const { return half_height * (1 - 0.2 * f) * thickness; }
  Eigen::Vector3d Center(double f) const {
    const double ground = RadiusY(f) + 0.0005;
    const double y =
        base.y() + (ground - base.y()) * SmoothStep(0.0, 1.0, f) + curl * std::sin(kPi * f);
    return {base.x() - lateral_slope * f * free_length, y, base.z() + f * free_length};
  }
};
using ToeFrames = std::array<ToeAxis, 5>;

ToeFrames AddToeTubes(const FootShapeParams& p, const WebRing& web, SweepBuilder& builder) {
  ToeFrames toes;
  const double length = p.length_m;
  const double tip_max = *std::max_element(p.toe_tip_ratio.begin(), p.toe_tip_ratio.end());
  for (int t = 0; t < 5; ++t) {
    const int c0 = kToeColumns[t], c1 = kToeColumns[t + 1];
    std::vector<int> loop = {web.top[c0]};
    for (int c = c0; c <= c1; ++c) loop.push_back(web.bottom[c]);
    for (int c = c1; c > c0; --c) loop.push_back(web.top[c]);
    Eigen::Vector3d low = builder.Point(loop[0]), high = low, sum = Eigen::Vector3d::Zero();
    for (int v : loop) {
      low = low.cwiseMin(builder.Point(v));
      high = high.cwiseMax(builder.Point(v));
      sum += builder.Point(v);
    }
    ToeAxis& axis = toes[t];
    axis.base = sum / static_cast<double>(loop.size());
    axis.base.x() = 0.5 * (low.x() + high.x());
    axis.half_width = 0.5 * (high.x() - low.x());
    axis.half_height = 0.5 * (high.y() - low.y());
    axis.free_length = p.toe_tip_ratio[t] / tip_max * length - axis.base.z();
    axis.lateral_slope = std::tan(t == 0 ? p.hallux_angle_rad : p.toe_splay_rad * (t - 1) * 0.8);
    axis.curl = (t == 0 ? 0.004 : 0.010) * length;
    axis.thickness = p.toe_thickness_scale;
    FootVertexInfo info;
    info.region = FootRegion::kToe;
    info.toe_share[t] = 1.0;
    const std::vector<double> stations =
        t == 0 ? std::vector<double>{0.3, 0.62, 0.9} : std::vector<double>{0.45, 0.86};
    std::vector<int> previous = loop;
    for (const double f : stations) {
      info.toe_fraction = f;
      std::vector<int> ring;
      for (int v : loop) {
        const Eigen::Vector3d offset = builder.Point(v) - axis.base;
        Eigen::Vector2d direction(offset.x() / axis.half_width, offset.y() / axis.half_height);
        direction.normalize();
        const Eigen::Vector3d center = axis.Center(f);
        ring.push_back(
            builder.AddVertex(center + Eigen::Vector3d(axis.RadiusX(f) * direction.x(),
                                                       axis.RadiusY(f) * direction.y(), 0),
                              info));
      }
      builder.Band(previous, ring);
      previous = ring;
    }
    info.toe_fraction = 1.0;
    Eigen::Vector3d tip = axis.Center(1.0);
    tip.y() = 0.75 * axis.RadiusY(1.0);
    builder.Fan(previous, builder.AddVertex(tip, info));
  }
  return toes;
}

// Rest joints from the construction's landmarks (docs/foot-model.md, "Joints").
Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor> JointPositions(
    const FootShapeParams& p, const FootProfiles& profiles, const FootGeometry& geometry,
    const ToeFrames& toes, double pivot_z) {
  const double length = p.length_m;
  Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor> joints(kFootNumJoints, 3);
  Eigen::Vector3d cut = Eigen::Vector3d::Zero();
  for (int v : geometry.leg_cut_loop) cut += geometry.vertices.row(v).transpose();
  joints.row(kFootRoot) = (cut / static_cast<double>(geometry.leg_cut_loop.size())).transpose();
  const double leg_center_z = pivot_z - 0.02 * length - 0.5 * p.leg_depth_ratio * length;
  joints.row(kFootAnkle) << 0.0, 0.23 * length, leg_center_z;
  joints.row(kFootBall) << -0.3 * p.foot_curve_ratio * length,
      0.45 * Profile(profiles.dorsum, 0.6) * length, 0.6 * length;
  for (int t = 0; t < 5; ++t) {
    const double mtp_z = (0.73 - p.ball_obliquity_ratio * t / 4.0) * length;
    const double height = (t == 0 ? 0.075 : 0.055 - 0.004 * t) * length;
    joints.row(FootToeProximal(t)) << toes[t].base.x(), height, mtp_z;
    joints.row(FootToeDistal(t)) = toes[t].Center(t == 0 ? 0.55 : 0.45).transpose();
  }
  return joints;
}

// Maps z affinely so that the heel's back is at z = 0 and the longest toe's tip at z = L, and
// shifts y so that the lowest sole vertex is on y = 0.
void NormaliseLength(const FootShapeParams& p, FootGeometry& geometry) {
  const double z_min = geometry.vertices.col(2).minCoeff();
  const double z_max = geometry.vertices.col(2).maxCoeff();
  const double scale = p.length_m / (z_max - z_min);
  geometry.vertices.col(2) = (geometry.vertices.col(2).array() - z_min) * scale;
  geometry.joints.col(2) = (geometry.joints.col(2).array() - z_min) * scale;
  const double y_min = geometry.vertices.col(1).minCoeff();
  geometry.vertices.col(1).array() -= y_min;
  geometry.joints.col(1).array() -= y_min;
}

// Flips every face when the sweep came out inward. The signed volume is taken about a
// point of the (planar) leg cut, so the opening contributes nothing.
void OrientOutward(FootGeometry& geometry) {
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();
  for (int v : geometry.leg_cut_loop) origin += geometry.vertices.row(v).transpose();
  origin /= static_cast<double>(geometry.leg_cut_loop.size());
  double volume = 0;
  for (Eigen::Index f = 0; f < geometry.faces.rows(); ++f) {
    const Eigen::Vector3d a = geometry.vertices.row(geometry.faces(f, 0)).transpose() - origin;
    const Eigen::Vector3d b = geometry.vertices.row(geometry.faces(f, 1)).transpose() - origin;
    const Eigen::Vector3d c = geometry.vertices.row(geometry.faces(f, 2)).transpose() - origin;
    volume += a.dot(b.cross(c)) / 6;
  }
  if (volume < 0) geometry.faces.col(1).swap(geometry.faces.col(2));
}

}  // namespace

FootGeometry BuildFootGeometry(const FootShapeParams& p) {
  const double length = p.length_m, ball = p.ball_width_ratio * length;
  const FootProfiles profiles = MakeProfiles(p);
  const double pivot_y = (p.instep_height_ratio + 0.045) * length;
  const double skin_gap = 0.02 * length;  // pivot to the skin of the ankle crease
  const double achilles_z = p.heel_protrusion_ratio * length;
  const double pivot_z = achilles_z + p.leg_depth_ratio * length + skin_gap;
  const Eigen::Vector3d pivot(0, pivot_y, pivot_z);
  const double cut_y = 0.5 * length;

  SweepBuilder builder;
  std::vector<std::vector<int>> rings;
  // Leg rings: horizontal slices from the cut down to the pivot's height.
  for (const double fraction : {1.0}) {
    RingSpec ring;
    ring.origin = Eigen::Vector3d(0, pivot_y + fraction * (cut_y - pivot_y), pivot_z);
    ring.direction = Eigen::Vector3d(0, 0, -1);
    ring.r_in = skin_gap;
    ring.r_out = pivot_z - achilles_z - 0.06 * fraction * p.leg_depth_ratio * length;
    ring.half_width_medial = ring.half_width_lateral =
        0.5 * p.leg_width_ratio * length * (1 - 0.12 * fraction);
    ring.exponent_in = ring.exponent_out = 2.2;
    rings.push_back(AddRing(builder, ring, FootRegion::kLeg));
  }
  // Elbow rings around the pivot, from horizontal (phi = 0) to vertical (phi = pi/2).
  const auto contour = HeelContour(p, pivot_y / length);
  const double u_pivot = pivot_z / length;
  const double body_half = 0.5 * Profile(profiles.breadth, u_pivot) * ball;
  const double share_pivot = Profile(profiles.medial_share, u_pivot);
  for (size_t k = 0; k < kElbowAnglesDeg.size(); ++k) {
    const double phi = kElbowAnglesDeg[k] * kPi / 180;
    RingSpec ring;
    ring.origin = pivot;
    ring.direction = Eigen::Vector3d(0, -std::sin(phi), -std::cos(phi));
    ring.r_in = skin_gap;
    ring.r_out = RayToContour(contour, Eigen::Vector2d(pivot_z, pivot_y),
                              Eigen::Vector2d(-std::cos(phi), -std::sin(phi)));
    const double w = phi / (0.5 * kPi);
    const double leg_half = 0.5 * p.leg_width_ratio * length;
    const double heel_half = 0.5 * p.heel_width_ratio * length;
    const double half = w < 0.5 ? leg_half + (heel_half - leg_half) * 2 * w
                                : heel_half + (body_half - heel_half) * (2 * w - 1);
    const double share = w < 0.5 ? 0.5 : 0.5 + (share_pivot - 0.5) * (2 * w - 1);
    ring.half_width_medial = 2 * half * share;
    ring.half_width_lateral = 2 * half * (1 - share);
    ring.widest_at = 0.5 + 0.2 * std::min(1.0, 2 * w);
    ring.exponent_in = 2.2;
    ring.exponent_out = 2.2 + 1.6 * w;
    rings.push_back(AddRing(builder, ring, k == 0 ? FootRegion::kLeg : FootRegion::kBody));
  }
  // Forward rings: vertical slices, widest near the flat sole.
  for (const double u : kForwardStations) {
    RingSpec ring;
    ring.origin = Eigen::Vector3d(0, pivot_y, u * length);
    ring.direction = Eigen::Vector3d(0, -1, 0);
    ring.r_in = pivot_y - Profile(profiles.dorsum, u) * length;
    ring.r_out = pivot_y;
    const double half = 0.5 * Profile(profiles.breadth, u) * ball;
    const double share = Profile(profiles.medial_share, u);
    const double bulge =
        p.medial_bulge_ratio * length * SmoothStep(0.39, 0.5, u) * (1 - SmoothStep(0.55, 0.68, u));
    ring.half_width_medial = 2 * half * share + bulge;
    ring.half_width_lateral = 2 * half * (1 - share);
    ring.x_center = -p.foot_curve_ratio * length * SmoothStep(0.45, 0.72, u);
    ring.widest_at = 0.7;
    ring.exponent_in = 2.2;
    ring.exponent_out = 3.8;
    rings.push_back(AddRing(builder, ring, FootRegion::kBody));
  }
  for (size_t r = 0; r + 1 < rings.size(); ++r) builder.Band(rings[r], rings[r + 1]);

  const WebRing web = AddWebRing(p, profiles, builder);
  builder.Zipper(rings.back(), NominalRingAngles(), web.loop, web.angles);
  const ToeFrames toes = AddToeTubes(p, web, builder);

  FootGeometry geometry = builder.Finish();
  geometry.leg_cut_loop = rings.front();
  OrientOutward(geometry);
  geometry.toe_center_x = web.toe_center_x;
  LiftArch(p, profiles, geometry);
  geometry.joints = JointPositions(p, profiles, geometry, toes, pivot_z);
  NormaliseLength(p, geometry);
  return geometry;
}

}  // namespace foot_internal
}  // namespace footscan
