#include "fitting/contact_labels.h"

#include <gtest/gtest.h>

#include "core/error.h"

namespace footscan {
namespace {

// A downward-facing grid of n x n vertices (spacing 2 mm) at height z, offset in x.
void AddGrid(int n, double z, double x0, std::vector<Eigen::Vector3d>& v,
             std::vector<Eigen::Vector3i>& f) {
  const int base = static_cast<int>(v.size());
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j) v.emplace_back(x0 + 0.002 * i, 0.002 * j, z);
  }
  for (int i = 0; i + 1 < n; ++i) {
    for (int j = 0; j + 1 < n; ++j) {
      const int a = base + i * n + j, b = a + n;
      f.emplace_back(a, a + 1, b);  // (+y) x (+x): normal -z, facing the glass
      f.emplace_back(a + 1, b + 1, b);
    }
  }
}

struct Mesh {
  VertexMatrix v;
  FaceMatrix f;
};

Mesh ToMesh(const std::vector<Eigen::Vector3d>& v, const std::vector<Eigen::Vector3i>& f) {
  Mesh m{VertexMatrix(static_cast<int>(v.size()), 3), FaceMatrix(static_cast<int>(f.size()), 3)};
  for (size_t i = 0; i < v.size(); ++i) m.v.row(static_cast<int>(i)) = v[i];
  for (size_t i = 0; i < f.size(); ++i) m.f.row(static_cast<int>(i)) = f[i];
  return m;
}

TEST(ContactLabels, ThresholdNormalAndIslands) {
  std::vector<Eigen::Vector3d> v;
  std::vector<Eigen::Vector3i> f;
  AddGrid(10, 0.0004, 0.0, v, f);  // 100 vertices 0.4 mm above the glass: contact
  AddGrid(10, 0.0015, 0.05, v, f);  // 1.5 mm above: beyond the 1 mm threshold
  AddGrid(2, 0.0, 0.10, v, f);      // a 4-vertex island: dropped
  const Mesh mesh = ToMesh(v, f);
  const ScanContact contact = LabelScanContact(mesh.v, mesh.f);
  EXPECT_EQ(contact.num_contact, 100);
  EXPECT_EQ(contact.num_islands, 1);
  EXPECT_EQ(contact.num_removed, 4);
  for (int i = 0; i < 100; ++i) EXPECT_TRUE(contact.labels[i]) << i;
  // Facing up (faces flipped): no contact however close.
  FaceMatrix flipped = mesh.f;
  flipped.col(1).swap(flipped.col(2));
  EXPECT_EQ(LabelScanContact(mesh.v, flipped).num_contact, 0);
  ContactLabelOptions wide;
  wide.max_distance_m = 0.002;
  EXPECT_EQ(LabelScanContact(mesh.v, mesh.f, wide).num_contact, 200);
}

TEST(ContactLabels, TransferAndIoU) {
  std::vector<Eigen::Vector3d> v;
  std::vector<Eigen::Vector3i> f;
  AddGrid(10, 0.0, 0.0, v, f);  // contact patch x, y in [0, 18] mm
  const Mesh scan = ToMesh(v, f);
  const ScanContact contact = LabelScanContact(scan.v, scan.f);
  VertexMatrix model(4, 3);
  model << 0.009, 0.009, -0.001,  // over the patch, below the glass: contact
      0.009, 0.009, 0.002,        // over the patch but 2 mm up: not
      0.030, 0.009, 0.0,          // 12 mm beside the patch: not (radius 8 mm)
      0.024, 0.009, 0.0;          // 6 mm beside: contact
  const std::vector<uint8_t> labels = TransferContact(model, scan.v, contact.labels);
  EXPECT_EQ(labels, (std::vector<uint8_t>{1, 0, 0, 1}));
  EXPECT_DOUBLE_EQ(ContactIoU({1, 1, 0, 0}, {1, 0, 1, 0}), 1.0 / 3.0);
  EXPECT_DOUBLE_EQ(ContactIoU({0, 0}, {0, 0}), 1.0);
  EXPECT_THROW(ContactIoU({1}, {1, 0}), InvalidArgument);
  ContactLabelOptions bad;
  bad.max_distance_m = -1;
  EXPECT_THROW(LabelScanContact(scan.v, scan.f, bad), InvalidArgument);
}

}  // namespace
}  // namespace footscan
