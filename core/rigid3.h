// A rigid transform in 3D: rotation (unit quaternion) and translation, named after the frames
// it maps between (`cam_from_world`, `world_from_foot`), as COLMAP does:
//   point_in_cam = cam_from_world * point_in_world
//   cam_from_foot = cam_from_world * world_from_foot
//   world_from_cam = cam_from_world.Inverse()
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <ostream>

namespace footscan {

struct Rigid3d {
  Eigen::Quaterniond rotation = Eigen::Quaterniond::Identity();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();

  Rigid3d() = default;
  Rigid3d(const Eigen::Quaterniond& rotation_in, const Eigen::Vector3d& translation_in)
      : rotation(rotation_in.normalized()), translation(translation_in) {}

  static Rigid3d Identity() { return Rigid3d(); }
  // From a 3x4 [R | t] or 4x4 matrix (R must be a rotation).
  static Rigid3d FromMatrix(const Eigen::Matrix<double, 3, 4>& matrix);
  // From an axis-angle vector (radians) and a translation.
  static Rigid3d FromAngleAxis(const Eigen::Vector3d& angle_axis,
                               const Eigen::Vector3d& translation);

  Eigen::Matrix<double, 3, 4> ToMatrix3x4() const;
  Eigen::Matrix4d ToMatrix4() const;
  Eigen::Vector3d AngleAxis() const;

  Rigid3d Inverse() const;

  // Applies the transform to a point.
  Eigen::Vector3d operator*(const Eigen::Vector3d& point) const {
    return rotation * point + translation;
  }
  // Composition: (a_from_b * b_from_c) = a_from_c.
  Rigid3d operator*(const Rigid3d& b_from_c) const {
    return Rigid3d(rotation * b_from_c.rotation, rotation * b_from_c.translation + translation);
  }

  // Where the frame's origin sits in the target frame's inverse, e.g. the camera centre in
  // world coordinates for cam_from_world.
  Eigen::Vector3d InverseTranslation() const { return -(rotation.inverse() * translation); }
};

// Angle of the relative rotation between a and b, radians.
double RotationDistance(const Rigid3d& a, const Rigid3d& b);

std::ostream& operator<<(std::ostream& stream, const Rigid3d& transform);

}  // namespace footscan
