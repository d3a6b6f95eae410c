// The contact deformation heat map: the sole's displacement field seen from below, its scale,
// the contact outline, and bad input rejected.
#include "sim/deformation_heatmap.h"

#include <gtest/gtest.h>

#include "core/error.h"
#include "sim/contact_deformation.h"

namespace footscan {
namespace {

FootFrame LoadedFrame(const Subject& subject, double load, double com) {
  MotionFrame frame;
  frame.pose = Eigen::VectorXd::Zero(39);
  frame.load_fraction = load;
  frame.com_fraction = com;
  frame.heel_share = 1.0 - com;
  frame.forefoot_share = com;
  return SimulateFootFrame(subject, frame);
}

int CountPixels(const Image& image, uint8_t b, uint8_t g, uint8_t r) {
  int count = 0;
  for (int y = 0; y < image.height(); ++y) {
    const uint8_t* row = image.Row(y);
    for (int x = 0; x < image.width(); ++x) {
      count += row[3 * x] == b && row[3 * x + 1] == g && row[3 * x + 2] == r;
    }
  }
  return count;
}

TEST(DeformationHeatmap, LoadedHeelShowsItsDisplacementAndContactOutline) {
  const Subject subject = MakeSubject(SubjectOptions{});
  const FootFrame foot = LoadedFrame(subject, 1.0, 0.0);
  DeformationHeatmapOptions options;
  options.colour_bar = false;
  const DeformationHeatmap map =
      MakeDeformationHeatmap(foot.fine_rigid, foot.deformation.fine_vertices,
                             subject.subdivision->fine_faces, foot.deformation.fine_contact,
                             options);
  // The sole carries the deepest displacement: 5-12 mm at full load over the heel
  // (docs/simulation.md: 10.0 mm), never more than any vertex's.
  const double all_max_mm =
      1e3 * (foot.deformation.fine_vertices - foot.fine_rigid).rowwise().norm().maxCoeff();
  EXPECT_GT(map.max_displacement_mm, 5.0);
  EXPECT_LE(map.max_displacement_mm, all_max_mm + 1e-6);
  EXPECT_DOUBLE_EQ(map.scale_max_mm, map.max_displacement_mm);
  // Picture = the foot's footprint at 2 px/mm plus the margins (1 px of round-up).
  const VertexMatrix& v = foot.deformation.fine_vertices;
  const double length_mm = 1e3 * (v.col(0).maxCoeff() - v.col(0).minCoeff());
  const double width_mm = 1e3 * (v.col(1).maxCoeff() - v.col(1).minCoeff());
  EXPECT_NEAR(map.image.width(), 2 * length_mm + 40, 2.0);
  EXPECT_NEAR(map.image.height(), 2 * width_mm + 40, 2.0);
  EXPECT_EQ(map.image.channels(), 3);
  // The contact outline is drawn in white; the background is dark grey.
  EXPECT_GT(CountPixels(map.image, 255, 255, 255), 100);
  EXPECT_GT(CountPixels(map.image, 40, 40, 40), map.image.width() * 20);
}

TEST(DeformationHeatmap, FootInTheAirHasNoDisplacementAndAFixedScale) {
  const Subject subject = MakeSubject(SubjectOptions{});
  const FootFrame foot = LoadedFrame(subject, 0.0, 0.5);
  DeformationHeatmapOptions options;
  options.max_mm = 10.0;
  const DeformationHeatmap map =
      MakeDeformationHeatmap(foot.fine_rigid, foot.deformation.fine_vertices,
                             subject.subdivision->fine_faces, foot.deformation.fine_contact,
                             options);
  EXPECT_LT(map.max_displacement_mm, 1e-6);
  EXPECT_DOUBLE_EQ(map.scale_max_mm, 10.0);
}

TEST(DeformationHeatmap, MismatchedInputIsRejected) {
  const VertexMatrix vertices = VertexMatrix::Zero(3, 3);
  FaceMatrix faces(1, 3);
  faces << 0, 1, 2;
  EXPECT_THROW(MakeDeformationHeatmap(vertices, VertexMatrix::Zero(4, 3), faces, {0, 0, 0}),
               InvalidArgument);
  EXPECT_THROW(MakeDeformationHeatmap(vertices, vertices, faces, {0, 0}), InvalidArgument);
  DeformationHeatmapOptions options;
  options.pixels_per_mm = 0.0;
  EXPECT_THROW(MakeDeformationHeatmap(vertices, vertices, faces, {0, 0, 0}, options),
               InvalidArgument);
}

}  // namespace
}  // namespace footscan
