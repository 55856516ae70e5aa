// The intermediate zone of a border on one mesh (§4): the faces of each of the two regions within
// geodesic distance d of the original border, d grown per region until that region's part of the
// zone exceeds a fraction (paper: 50%) of the region's area. The contour flow may not leave it.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <string>
#include <vector>

#include "icomp/core/error.hpp"
#include "icomp/core/mesh.hpp"
#include "icomp/spatial/geodesic.hpp"

namespace icomp {

struct ZoneOptions {
  double area_fraction = 0.5;  // §4: d grows until the zone holds more than this share of each region's area
  double distance = -1;        // > 0: a fixed geodesic distance instead (both regions)
};

// zone (#F, 1 = inside) from the #V geodesic distance to the border and the #F side map
// (0 / 1 = the two regions, -1 = elsewhere). A face's distance is its farthest corner's, so a zone
// face lies entirely within d.
inline std::vector<char> intermediate_zone(const Mesh& mesh, const Eigen::VectorXi& side,
                                           const Eigen::VectorXd& vertex_distance, const ZoneOptions& options) {
  const int nf = mesh.num_faces();
  std::vector<char> zone(nf, 0);
  const Eigen::VectorXd area = face_areas(mesh.V, mesh.F);
  Eigen::VectorXd face_distance(nf);
  for (int f = 0; f < nf; ++f)
    face_distance(f) = std::max({vertex_distance(mesh.F(f, 0)), vertex_distance(mesh.F(f, 1)), vertex_distance(mesh.F(f, 2))});
  for (int s = 0; s < 2; ++s) {
    std::vector<int> faces;
    double total = 0;
    for (int f = 0; f < nf; ++f)
      if (side(f) == s) { faces.push_back(f); total += area(f); }
    std::stable_sort(faces.begin(), faces.end(), [&](int a, int b) { return face_distance(a) < face_distance(b); });
    double d = options.distance;
    if (d <= 0) {
      double accumulated = 0;
      d = faces.empty() ? 0.0 : face_distance(faces.back());
      for (int f : faces) {
        accumulated += area(f);
        if (accumulated > options.area_fraction * total) { d = face_distance(f); break; }
      }
    }
    for (int f : faces)
      if (face_distance(f) <= d) zone[f] = 1;
  }
  return zone;
}

// The zone around a border loop (geodesic distance from its vertices).
inline Expected<std::vector<char>> intermediate_zone(const Mesh& mesh, const GeodesicSolver& geodesic,
                                                     const Eigen::VectorXi& side, const std::vector<int>& loop,
                                                     const ZoneOptions& options) {
  ICOMP_TRY_ASSIGN(const Eigen::VectorXd distance, geodesic.from_vertices(loop));
  return intermediate_zone(mesh, side, distance, options);
}

// An explicit zone from a face list (the user's edit, §4); faces outside the two regions are ignored.
inline Expected<std::vector<char>> zone_from_faces(const Mesh& mesh, const Eigen::VectorXi& side,
                                                   const std::vector<int>& faces, const std::string& who) {
  std::vector<char> zone(mesh.num_faces(), 0);
  for (int f : faces) {
    if (f < 0 || f >= mesh.num_faces())
      return make_error(ErrorCode::InvalidArgument, who + ": zone face " + std::to_string(f) + " out of range");
    if (side(f) >= 0) zone[f] = 1;
  }
  return zone;
}

}  // namespace icomp
