// The consumer's own Eigen code, compiled without icomp's headers or settings.
#include <Eigen/Core>

Eigen::Matrix4d consumer_inverse_frame(const Eigen::Matrix4d& frame) {
  Eigen::Matrix4d inverse = Eigen::Matrix4d::Identity();
  inverse.topLeftCorner<3, 3>() = frame.topLeftCorner<3, 3>().transpose();
  inverse.topRightCorner<3, 1>() = -inverse.topLeftCorner<3, 3>() * frame.topRightCorner<3, 1>();
  return inverse;
}
