// The kit a collection will give, as far as the collection can tell before anything is deformed:
// per slot the meshes that give it, per border the meshes with a loop there, and the components
// that lack a loop towards a slot every pick fills dropped as build drops them
// (assembly/kit_invariants.hpp). build_collection chooses between label policies by it; inspect
// prints it; build's kit can only have fewer components (a stage may still fail on one).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "icomp/assembly/kit.hpp"
#include "icomp/collection/collection.hpp"

namespace icomp {

struct KitPrediction {
  Kit kit;                             // slots, borders and components without geometry
  std::vector<std::string> left_out;   // "<component id>: no loop on border <name>"
  std::uint64_t combinations = 0;      // count_combinations(kit)
  int possible = 0;                    // coverage's denominator: usable meshes × input slots
};

inline KitPrediction predict_kit(const Collection& c) {
  KitPrediction p;
  Kit& kit = p.kit;
  kit.name = c.name;
  for (const Slot& s : c.slots) kit.slots.push_back({s.name, s.label, s.instance, s.optional});
  for (const Border& b : c.borders)
    if (b.num_loops() > 0) kit.borders.push_back({b.name, c.slots[b.slot_a].name, c.slots[b.slot_b].name, "", {}, {}});
  int usable = 0;
  for (size_t m = 0; m < c.meshes.size(); ++m) {
    kit.meshes.push_back(c.mesh_id(static_cast<int>(m)));
    usable += m < c.face_slot.size() && c.face_slot[m].size() > 0;
  }
  for (const Slot& s : c.slots)
    for (int m : s.meshes) {
      KitComponent component;
      component.mesh = c.mesh_id(m);
      component.slot = s.name;
      component.id = component.mesh + "/" + s.name;
      for (const Border& b : c.borders)
        if ((c.slots[b.slot_a].name == s.name || c.slots[b.slot_b].name == s.name) && !b.loops[m].empty())
          component.connections.push_back({b.name, "", Eigen::Matrix4d::Identity()});
      kit.components.push_back(component);
    }
  const std::vector<std::string> missing = missing_required_frames(kit);
  std::vector<KitComponent> kept;
  for (size_t i = 0; i < kit.components.size(); ++i)
    if (missing[i].empty()) kept.push_back(kit.components[i]);
    else p.left_out.push_back(kit.components[i].id + ": no loop on border " + missing[i]);
  kit.components = std::move(kept);
  p.combinations = count_combinations(kit);
  p.possible = usable * c.input_slots;
  return p;
}

}  // namespace icomp
