// Uses the installed headers: builds a tetrahedron, checks it is a closed genus-0 manifold.
#include <icomp/icomp.hpp>

#include <cstdio>

int main() {
  icomp::Mesh m;
  m.name = "tet";
  m.V.resize(4, 3);
  m.V << 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1;
  m.F.resize(4, 3);
  m.F << 0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3;
  if (!icomp::validate_mesh(m)) return 1;
  const icomp::ManifoldReport r = icomp::check_manifold(m, icomp::build_topology(m));
  std::printf("consumer: closed=%d genus=%d\n", r.is_closed_manifold(), r.genus());
  return r.is_closed_manifold() && r.genus() == 0 ? 0 : 1;
}
