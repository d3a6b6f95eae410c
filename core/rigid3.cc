#include "core/rigid3.h"

#include <cmath>

namespace footscan {

Rigid3d Rigid3d::FromMatrix(const Eigen::Matrix<double, 3, 4>& matrix) {
  return Rigid3d(Eigen::Quaterniond(Eigen::Matrix3d(matrix.leftCols<3>())), matrix.col(3));
}

Rigid3d Rigid3d::FromAngleAxis(const Eigen::Vector3d& angle_axis,
                               const Eigen::Vector3d& translation) {
  const double angle = angle_axis.norm();
  if (angle < 1e-15) return Rigid3d(Eigen::Quaterniond::Identity(), translation);
  return Rigid3d(Eigen::Quaterniond(Eigen::AngleAxisd(angle, angle_axis / angle)), translation);
}

Eigen::Matrix<double, 3, 4> Rigid3d::ToMatrix3x4() const {
  Eigen::Matrix<double, 3, 4> matrix;
  matrix.leftCols<3>() = rotation.toRotationMatrix();
  matrix.col(3) = translation;
  return matrix;
}

Eigen::Matrix4d Rigid3d::ToMatrix4() const {
  Eigen::Matrix4d matrix = Eigen::Matrix4d::Identity();
  matrix.topRows<3>() = ToMatrix3x4();
  return matrix;
}

Eigen::Vector3d Rigid3d::AngleAxis() const {
  Eigen::AngleAxisd aa(rotation);
  return aa.angle() * aa.axis();
}

Rigid3d Rigid3d::Inverse() const {
  const Eigen::Quaterniond inverse_rotation = rotation.inverse();
  return Rigid3d(inverse_rotation, -(inverse_rotation * translation));
}

double RotationDistance(const Rigid3d& a, const Rigid3d& b) {
  return a.rotation.angularDistance(b.rotation);
}

std::ostream& operator<<(std::ostream& stream, const Rigid3d& transform) {
  const Eigen::Quaterniond& q = transform.rotation;
  stream << "Rigid3d(q_wxyz=[" << q.w() << ", " << q.x() << ", " << q.y() << ", " << q.z()
         << "], t=[" << transform.translation.x() << ", " << transform.translation.y() << ", "
         << transform.translation.z() << "])";
  return stream;
}

}  // namespace footscan
