// Loop ears: a loop that turns around a single face (its edges a → v and v → c both on face
// (a, v, c)) pins all three corners of that face to the common loop (§5.2), where consecutive loop
// vertices lie on one straight common-loop segment; the face is flattened to zero area, and its
// normal, which the seam stage (§7.1) reads and turns, becomes noise. Moving the face to the other
// side takes v off the loop and lets the loop run along the face's third edge a → c instead.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "icomp/core/topology.hpp"

namespace icomp {

// loop: one closed border loop of the mesh (F, topology) between slot_a and slot_b; face_slot: per
// face its slot. Every ear face moves to the other slot and its middle vertex leaves the loop,
// until no ear is left (a loop of three vertices stays). Returns how many faces moved.
inline int cut_loop_ears(const Eigen::MatrixXi& F, const Topology& topology, Eigen::VectorXi& face_slot, int slot_a,
                         int slot_b, std::vector<int>& loop) {
  auto holds = [&](int f, int v) { return f >= 0 && (F(f, 0) == v || F(f, 1) == v || F(f, 2) == v); };
  int moved = 0;
  for (bool changed = true; changed && loop.size() > 3;) {
    changed = false;
    for (size_t i = 0; i < loop.size() && loop.size() > 3;) {
      const size_t n = loop.size();
      const int a = loop[(i + n - 1) % n], v = loop[i], c = loop[(i + 1) % n];
      const int e = topology.edge_between(a, v);
      int ear = -1;
      for (int side = 0; e >= 0 && side < 2; ++side)
        if (holds(topology.EF(e, side), c)) ear = topology.EF(e, side);
      if (ear < 0) {  // an ear face holds a, v and c, so edge (a, c) exists too
        ++i;
        continue;
      }
      face_slot(ear) = face_slot(ear) == slot_a ? slot_b : slot_a;
      loop.erase(loop.begin() + static_cast<long>(i));
      ++moved;
      changed = true;
    }
  }
  return moved;
}

}  // namespace icomp
