// Printability check for a finished component (§6): closed, consistently oriented 2-manifold with
// positive enclosed volume, and its genus. Our own oracle beside manifold-3d's (tests/node), built
// on core/topology.hpp check_manifold.
#pragma once

#include <string>

#include "icomp/core/mesh.hpp"
#include "icomp/core/topology.hpp"

namespace icomp {

struct WatertightReport {
  bool closed = false;      // no boundary edges
  bool manifold = false;    // no edge with >2 faces, no pinched vertex, no degenerate/duplicate face
  bool oriented = false;    // neighbouring faces agree on every shared edge
  double volume = 0;        // signed enclosed volume (positive = outward normals)
  int genus = 0;            // per-component genus sum; meaningful when closed and manifold
  int components = 0;       // face-connected pieces
  std::string problems;     // one line per violation kind, naming the mesh; empty when printable

  bool ok() const { return closed && manifold && oriented && volume > 0; }
};

inline WatertightReport check_watertight(const Mesh& mesh) {
  WatertightReport r;
  const std::string who = mesh.name.empty() ? std::string("component") : mesh.name;
  const ManifoldReport m = check_manifold(mesh, build_topology(mesh));
  r.closed = m.boundary_edges.empty();
  r.manifold = m.non_manifold_edges.empty() && m.non_manifold_vertices.empty() &&
               m.degenerate_faces.empty() && m.duplicate_faces.empty();
  r.oriented = m.inconsistent_edges.empty();
  r.volume = signed_volume(mesh.V, mesh.F);
  r.genus = m.genus();
  r.components = m.components;
  r.problems = m.describe(who);
  if (mesh.F.rows() == 0) r.problems += who + ": no faces\n";
  if (r.closed && r.manifold && r.oriented && !(r.volume > 0))
    r.problems += who + ": enclosed volume " + std::to_string(r.volume) + " is not positive (inside out)\n";
  return r;
}

}  // namespace icomp
