// Standard foot measurements of a mesh standing on the plane z = 0 (world frame, z up,
// metres), after ISO 7250-1 and the foot-anthropometry literature (Kouchi 2003; Witana et al.
// 2006; Williams & McClay 2000 for the arch height index). docs/measurements.md defines each
// one exactly; in short, with the foot axis the principal axis of the footprint (the convex
// hull of the mesh projected on z = 0), heel to toe:
//   foot length    heel point (pternion) to the tip of the longest toe, along the axis
//   ball width     breadth across the axis between the most medial (MT) and most lateral (MF)
//                  points of the forefoot (55 % to 85 % of the length from the heel)
//   heel width     breadth across the axis of the section at 16 % of the length, below 15 %
//                  of the length above the ground
//   ball girth     tape-measure (convex hull) perimeter of the vertical section through MT, MF
//   instep girth   the same for the vertical section across the axis at 50 % of the length
//   arch height    dorsal height at 50 % of the length (Williams & McClay)
//   arch height index = arch height / truncated foot length (heel to MT along the axis)
#pragma once

#include "core/mesh.h"
#include "fitting/foot_model_builder.h"

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include <string>

namespace footscan {

struct FootMeasurementOptions {
  FootSide side = FootSide::kRight;  // decides which side of the axis is medial
  double heel_station = 0.16;        // heel width station, fraction of the length, (0, 0.5)
  double heel_max_height = 0.15;     // heel width below this height / length, (0, 1]
  double instep_station = 0.50;      // instep girth and arch height station, (0, 1)
  double ball_begin = 0.55;          // forefoot region searched for MT and MF, fraction
  double ball_end = 0.85;            //   of the length, 0 < begin < end < 1
  double tie_tolerance_m = 0.001;    // points within this of the extreme share MT / MF, > 0

  void Check() const;  // throws InvalidArgument naming the field
};

struct FootMeasurements {
  double foot_length_m = 0;
  double ball_width_m = 0;
  double heel_width_m = 0;
  double ball_girth_m = 0;
  double instep_girth_m = 0;
  double arch_height_m = 0;
  double truncated_length_m = 0;  // heel point to MT along the axis
  double arch_height_index = 0;   // arch_height_m / truncated_length_m
  // The foot axis on the ground: from the heel point towards the toes (unit, z = 0).
  Eigen::Vector3d heel_point = Eigen::Vector3d::Zero();  // pternion, projected on z = 0
  Eigen::Vector3d axis_direction = Eigen::Vector3d::UnitX();
  Eigen::Vector3d medial_ball_point = Eigen::Vector3d::Zero();   // MT
  Eigen::Vector3d lateral_ball_point = Eigen::Vector3d::Zero();  // MF

  std::string Table() const;      // a readable table in millimetres
  nlohmann::json ToJson() const;  // metres, with "format_version"
};

// Measures a foot mesh (closed or with an opening at the leg). Throws InvalidArgument for an
// empty mesh or one that does not stand on z = 0 (lowest point more than 5 mm off), and
// NumericalError when a section is empty (e.g. a mesh that is not a foot).
FootMeasurements MeasureFoot(const VertexMatrix& vertices, const FaceMatrix& faces,
                             const FootMeasurementOptions& options = {});

// The world frame of a foot in the model frame (y up, z forward): world x = model z,
// world y = model x, world z = model y (a proper rotation), then lifted to stand on z = 0.
VertexMatrix FootModelToWorld(const VertexMatrix& model_vertices);

}  // namespace footscan
