// A pin to print instead of cutting filament (#34): a cylinder of the pin's diameter and length with
// both ends chamfered, so it starts into its holes (which are the pin's diameter plus the kit's
// clearance: connector.hpp) and prints standing on an end without a brim. A closed, outward-facing
// genus-0 solid in millimetres, its axis along +Z from the origin.
#pragma once

#include <Eigen/Core>

#include <algorithm>
#include <cmath>
#include <string>

#include "icomp/core/error.hpp"
#include "icomp/core/mesh.hpp"

namespace icomp {

// segments: around the axis; the chamfer is a fifth of the diameter, at most 0.3 mm.
inline Expected<Mesh> printed_pin(double diameter_mm, double length_mm, int segments = 32) {
  if (!(diameter_mm > 0) || !(length_mm > 0) || !std::isfinite(diameter_mm * length_mm) || segments < 3)
    return make_error(ErrorCode::InvalidArgument, "printed pin: diameter and length must be positive");
  const double r = 0.5 * diameter_mm, chamfer = std::min({0.2 * diameter_mm, 0.3, 0.25 * length_mm});
  const double ring_z[4] = {0, chamfer, length_mm - chamfer, length_mm};
  const double ring_r[4] = {r - chamfer, r, r, r - chamfer};
  Mesh pin;
  pin.name = "pin";
  pin.V.resize(4 * segments + 2, 3);
  for (int k = 0; k < 4; ++k)
    for (int s = 0; s < segments; ++s) {
      const double a = 2 * M_PI * s / segments;
      pin.V.row(k * segments + s) << ring_r[k] * std::cos(a), ring_r[k] * std::sin(a), ring_z[k];
    }
  const int bottom = 4 * segments, top = bottom + 1;
  pin.V.row(bottom) << 0, 0, 0;
  pin.V.row(top) << 0, 0, length_mm;
  pin.F.resize(2 * 3 * segments + 2 * segments, 3);
  int f = 0;
  for (int k = 0; k < 3; ++k)
    for (int s = 0; s < segments; ++s) {
      const int a = k * segments + s, b = k * segments + (s + 1) % segments, c = a + segments, d = b + segments;
      pin.F.row(f++) << a, b, d;  // counter-clockwise seen from outside
      pin.F.row(f++) << a, d, c;
    }
  for (int s = 0; s < segments; ++s) {
    pin.F.row(f++) << bottom, (s + 1) % segments, s;
    pin.F.row(f++) << top, 3 * segments + s, 3 * segments + (s + 1) % segments;
  }
  return pin;
}

}  // namespace icomp
