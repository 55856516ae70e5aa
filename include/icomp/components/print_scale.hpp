// Print size (§6, §8 printing): the uniform factor that scales an assembled figure so its height
// along the up axis is print_height_mm. Kits are built in millimetres after applying it, so the
// connector parameters (mm) mean what a printer expects.
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <string>

#include "icomp/core/error.hpp"

namespace icomp {

struct PrintScaleOptions {
  double print_height_mm = 80;  // height of the printed assembled figure
  int up_axis = 1;              // 0 = x, 1 = y (glTF convention), 2 = z
};

// assembled_size: extent of the assembled figure's bounding box in model units (x, y, z).
inline Expected<double> print_scale_factor(const Eigen::Vector3d& assembled_size,
                                           const PrintScaleOptions& options = {}) {
  if (options.up_axis < 0 || options.up_axis > 2)
    return make_error(ErrorCode::InvalidArgument,
                      "print scale: up_axis " + std::to_string(options.up_axis) + " is not 0, 1 or 2");
  if (!(options.print_height_mm > 0) || !std::isfinite(options.print_height_mm))
    return make_error(ErrorCode::InvalidArgument,
                      "print scale: print_height_mm " + std::to_string(options.print_height_mm) +
                          " must be positive");
  const double height = assembled_size(options.up_axis);
  if (!(height > 0) || !std::isfinite(height))
    return make_error(ErrorCode::InvalidArgument,
                      "print scale: the assembled figure has height " + std::to_string(height) +
                          " along axis " + std::to_string(options.up_axis));
  return options.print_height_mm / height;
}

// Same, from the assembled figure's vertices (#V by 3).
inline Expected<double> print_scale_factor(const Eigen::MatrixXd& assembled_vertices,
                                           const PrintScaleOptions& options = {}) {
  if (assembled_vertices.rows() == 0 || assembled_vertices.cols() != 3)
    return make_error(ErrorCode::InvalidArgument, "print scale: no assembled vertices (#V by 3)");
  const Eigen::Vector3d size =
      (assembled_vertices.colwise().maxCoeff() - assembled_vertices.colwise().minCoeff()).transpose();
  return print_scale_factor(size, options);
}

}  // namespace icomp
