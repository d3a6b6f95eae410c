// The simulator's own ground-contact soft-tissue model (independent of the deformation
// network footscan learns; docs/simulation.md has the model, its parameters and pictures).
//
// 1. Placement under load. The posed foot is rigid; its placement is corrected (a pitch about
//    world y through the forefoot's lowest point and a vertical shift, iterated) so that the
//    lowest point of the heel region lies at -s_heel and that of the forefoot region at
//    -s_forefoot, where a region carrying the share w of a load L sinks, as a Hertzian contact
//    does, by s = D (L w)^(2/3) (D: its sink under the whole body weight, 9 mm heel, 8 mm
//    forefoot). A lifted heel (heel raise) is placed at +tan(lift) (x_ball - x_heel) instead.
// 2. Pressing. Every vertex with z < 0 is pressed onto the glass (z = 0): contact. From the
//    penetration p_u >= 0 of the fine vertices and their horizontal areas A_u a smooth field
//    of the displaced tissue is formed, F(x) = sum_u p_u A_u G_r(x_h - u_h) (2-D Gaussian of
//    radius r), and every vertex moves by
//      rise (z > 0 only):  dz = F(x) psi(z),  psi(z) = (z / h) exp(1 - z / h)
//      bulge (sideways):   dx_h = -beta r grad F(x) exp(-max(z, 0) / h_b)
//    psi(0) = 0 keeps the surface continuous at the contact rim and dz >= 0 keeps every vertex
//    at z >= 0; the bulge pushes tissue outward from the contact patches with a smooth falloff.
//    beta is solved (secant, linear in beta) so that the fine mesh's volume equals the rigid
//    foot's: roughly volume-preserving.
// 3. The field is a function of space, built from the fine mesh, and applied to the fine and
//    the coarse (model) mesh alike; each mesh's contact labels are its vertices on the glass
//    (z <= kContactEpsilonM; pressed vertices are exactly 0). Nothing is below the glass.
#pragma once

#include <Eigen/Core>

#include <cstdint>
#include <vector>

#include "core/mesh.h"
#include "core/rigid3.h"
#include "sim/motions.h"
#include "sim/subjects.h"

namespace footscan {

inline constexpr double kContactEpsilonM = 1e-12;  // a vertex on the glass: z <= this

struct ContactOptions {
  double heel_sink_m = 0.009;       // heel sink under the whole body weight, metres, >= 0
  double forefoot_sink_m = 0.008;   // forefoot sink under the whole body weight, metres, >= 0
  double sink_exponent = 2.0 / 3.0; // s = D (L w)^exponent (Hertz: 2/3), (0, 2]
  double heel_region_max = 0.30;    // heel region: length fraction < this, (0, 1)
  double forefoot_region_min = 0.55;  // forefoot region: length fraction in [min, max]
  double forefoot_region_max = 0.85;
  double smoothing_radius_m = 0.012;  // r of the Gaussian, metres, > 0
  double rise_height_m = 0.006;       // h of psi, metres, > 0
  double bulge_height_m = 0.020;      // h_b of the bulge falloff, metres, > 0
  double max_bulge_gain = 6.0;        // beta in [0, max], >= 0
  bool preserve_volume = true;        // false: beta = 0 (no bulge)
  int placement_iterations = 6;       // >= 1

  void Check() const;  // throws InvalidArgument naming the field
};

// Sink of a region under load share `share` of load `load_fraction` (metres).
double RegionSink(double full_sink_m, double load_fraction, double share, double exponent);

struct ContactDeformation {
  VertexMatrix fine_vertices;      // deformed fine mesh, world, every z >= 0
  VertexMatrix coarse_vertices;    // deformed model mesh, world, every z >= 0
  std::vector<uint8_t> fine_contact;    // 1: on the glass
  std::vector<uint8_t> coarse_contact;
  double max_penetration_m = 0.0;  // deepest fine vertex of the rigid foot below the glass
  double bulge_gain = 0.0;         // beta
  double rigid_volume_m3 = 0.0;    // fine mesh, rigid (relative to a fixed reference point)
  double pressed_volume_m3 = 0.0;  // pressed and risen, before the bulge (beta = 0)
  double deformed_volume_m3 = 0.0;
  double contact_area_m2 = 0.0;    // area of fine triangles with all three vertices in contact
};

// Presses rigid (undeformed, possibly penetrating) world-frame meshes onto the glass.
ContactDeformation DeformOnGlass(const VertexMatrix& fine_rigid, const FaceMatrix& fine_faces,
                                 const VertexMatrix& coarse_rigid, const ContactOptions& options);

// One simulated frame of a subject in a motion: parameters, placement, rigid and deformed
// meshes.
struct FootFrame {
  SuprParams params;               // model parameters (pose mirrored for a left foot)
  Rigid3d world_from_model;        // rest placement corrected for the load (step 1)
  double heel_target_z_m = 0.0;    // where step 1 put the heel region's lowest point
  double forefoot_target_z_m = 0.0;
  VertexMatrix coarse_rigid;       // posed model mesh in the world, before pressing
  VertexMatrix fine_rigid;         // its subdivision
  ContactDeformation deformation;
  // The closed shank on the deformed fine mesh's leg cut (sim/subjects.h MakeShankMesh), along
  // the root joint's posed y axis; empty when the subject has no shank. Never near the glass,
  // so it takes no part in the contact (labels and deformation are the foot's alone).
  ShankMesh shank;
};

FootFrame SimulateFootFrame(const Subject& subject, const MotionFrame& frame,
                            const ContactOptions& options = {});

// Signed volume of a (possibly open) mesh relative to `reference` (divergence theorem); the
// difference of two such volumes with the same open boundary and reference is exact.
double MeshVolume(const VertexMatrix& vertices, const FaceMatrix& faces,
                  const Eigen::Vector3d& reference);

}  // namespace footscan
