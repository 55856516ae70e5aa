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
  int optional = 0;
  for (const KitSlot& s : kit.slots) {
    optional += s.optional;
    const bool has = std::any_of(kit.components.begin(), kit.components.end(), [&](const KitComponent& c) { return c.slot == s.name; });
    if (!has && !s.optional)
      return make_error(ErrorCode::Collection, "slot " + s.name + " has no component left (see the warnings for why each was left out)");
  }
  if (optional > kMaxOptionalSlots)
    return make_error(ErrorCode::Collection, std::to_string(optional) + " optional slots; a kit can count its combinations with at most " +
                                                 std::to_string(kMaxOptionalSlots));
  if (count_combinations(kit) == 0)
    return make_error(ErrorCode::Collection, "no pick of the kit's components assembles");
  return {};
}

}  // namespace icomp
