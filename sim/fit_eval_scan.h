// Simulated scans for the fitting's tests and benchmarks: what a reconstruction of a frame
// looks like, made from the simulator's true deformed fine foot mesh: Gaussian noise along the
// normals (a reconstruction's ~0.3 mm), a few holes, and no top (the scanned volume ends below
// the leg cut, so the cut's rim is never seen).
#pragma once

#include <cstdint>

#include "core/mesh.h"
#include "sim/contact_deformation.h"
#include "sim/motions.h"
#include "sim/subjects.h"

namespace footscan {

struct SimulatedScanOptions {
  double noise_m = 0.0003;      // standard deviation along the normal, metres, >= 0
  int num_holes = 3;            // holes (discs of missing faces), >= 0
  double hole_radius_m = 0.006;  // metres, > 0
  double top_cut_m = 0.09;      // faces with a vertex higher than this are dropped, metres, > 0
  uint64_t seed = 1;

  void Check() const;  // throws InvalidArgument naming the field
};

struct SimulatedScan {
  VertexMatrix vertices;  // world, metres
  FaceMatrix faces;
  std::vector<int> source_vertex;  // fine vertex of every scan vertex
};

SimulatedScan MakeSimulatedScan(const VertexMatrix& fine_vertices, const FaceMatrix& fine_faces,
                                const SimulatedScanOptions& options = {});

// A subject's simulated frame and its scan, for tests: the frame (truth) and the scan.
struct SimulatedScanFrame {
  FootFrame frame;
  SimulatedScan scan;
};
SimulatedScanFrame SimulateScanFrame(const Subject& subject, const MotionFrame& motion,
                                     const SimulatedScanOptions& options = {});

}  // namespace footscan
