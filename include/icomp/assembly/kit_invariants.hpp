// What every kit holds before it is written: each component has a connection frame on every
// border of its slot, except on a border to an optional slot (which then stays empty with it);
// every non-optional slot has a component; the optional slots are few enough to count; and the
// kit assembles at least one object. A component that breaks the first rule (its mesh's part
// meets a neighbour the kit needs in a way that gave no loop there) is left out, with a warning
// naming it, the border and why, so that `combinations` is exactly what `assemble` accepts.
#pragma once

#include <algorithm>
#include <string>
#include <vector>

#include "icomp/assembly/kit.hpp"
#include "icomp/build_types.hpp"
#include "icomp/collection/collection.hpp"
#include "icomp/core/error.hpp"

namespace icomp {

inline Status keep_assembling_components(Kit& kit, BuildReport& report) {
  const std::vector<std::string> missing = missing_required_frames(kit);
  std::vector<KitComponent> kept;
  for (size_t i = 0; i < kit.components.size(); ++i) {
    KitComponent& c = kit.components[i];
    if (missing[i].empty()) { kept.push_back(std::move(c)); continue; }
    report.warnings.push_back(build_warning("component_left_out", c.id + " has no cap on border '" + missing[i] +
                                            "' (no loop of its mesh there), which every pick needs; left out of the kit",
                                            c.mesh, missing[i], c.slot));
    report.components.erase(std::remove_if(report.components.begin(), report.components.end(),
                                           [&](const ComponentReport& r) { return r.id == c.id; }),
                            report.components.end());
  }
  kit.components = std::move(kept);
  const std::string problem = kit_invariant_problem(kit);
  if (!problem.empty()) return make_error(ErrorCode::Collection, problem + " (see the warnings for what was left out)");
  return {};
}

}  // namespace icomp
