// Ground-contact labels: which parts of the sole touch the glass.
//  1. On the scan: a vertex is in contact when its signed distance to the glass top (z = 0,
//     world frame) is at most `max_distance_m` (and at least -max_distance_m: reconstructions
//     put noise on both sides) and its normal faces the glass (n_z <= -cos(max_normal_angle));
//     connected islands of contact vertices smaller than `min_island_vertices` are dropped.
//  2. On the fitted model: model vertex v is in contact when a scan contact vertex lies within
//     `transfer_radius_m` of it horizontally and it is within `transfer_max_height_m` of the glass,
//     or when it is `penetration_contact_m` or more below the glass. This is
//     the contact vector c (one label per model vertex, 266 for SUPR-Foot) that conditions the
//     deformation network (paper eq. 6).
#pragma once

#include <cstdint>
#include <vector>

#include "core/mesh.h"

namespace footscan {

struct ContactLabelOptions {
  double glass_z_m = 0.0;             // height of the glass top, metres (world z)
  double max_distance_m = 0.001;      // |signed distance to the glass| for contact, metres, > 0
  double max_normal_angle_rad = 1.0;  // normal within this of straight down, (0, pi]
  int min_island_vertices = 8;        // smaller connected contact islands are dropped, >= 1
  // Model vertex to the nearest scan contact vertex, horizontally, metres, > 0.
  double transfer_radius_m = 0.008;
  // Model vertex at most this above the glass, metres, > 0 (the linear model's contact
  // vertices sink below the glass where the real sole is pressed flat).
  double transfer_max_height_m = 0.0005;
  // Model vertex at least this far below the glass, metres, >= 0: in contact without scan
  // contact nearby (the linear model penetrates there, the simulator's truth rule; curled toes'
  // coarse tips do while their smooth surface stays above the glass).
  double penetration_contact_m = 0.0002;

  void Check() const;  // throws InvalidArgument naming the field
};

struct ScanContact {
  std::vector<uint8_t> labels;  // one per scan vertex, 1 = touches the glass
  int num_contact = 0;
  int num_islands = 0;          // kept islands
  int num_removed = 0;          // vertices in dropped islands
};

// Labels a scan (world frame, metres). Throws InvalidArgument when the face indices are invalid.
ScanContact LabelScanContact(const VertexMatrix& vertices, const FaceMatrix& faces,
                             const ContactLabelOptions& options = {});

// The model's contact vector from the scan's contact vertices, for model vertices in the world.
std::vector<uint8_t> TransferContact(const VertexMatrix& model_vertices,
                                     const VertexMatrix& scan_vertices,
                                     const std::vector<uint8_t>& scan_labels,
                                     const ContactLabelOptions& options = {});

// Intersection over union of two label vectors of equal length (1 when both are empty).
double ContactIoU(const std::vector<uint8_t>& a, const std::vector<uint8_t>& b);

}  // namespace footscan
