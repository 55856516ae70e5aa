// Chimera assembly: given one component per slot (a "pick"), place every component rigidly through
// the connection frames so that mating caps coincide, and merge them into one labelled mesh.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "icomp/assembly/kit.hpp"
#include "icomp/core/error.hpp"
#include "icomp/core/mesh.hpp"

namespace icomp {

using Pick = std::map<std::string, std::string>;  // slot name → mesh name

struct Placement {
  int component = -1;                               // index into Kit::components
  Eigen::Matrix4d transform = Eigen::Matrix4d::Identity();  // component coordinates → assembly
  int border = -1;  // the border (index into Kit::borders) it was placed across; -1 for the root
};

// Checks a pick against the kit: every named slot and mesh exists and has a component; every
// non-optional slot is picked; the picked slots are connected; across every border between two
// picked slots both components have a frame (count_combinations counts exactly these picks).
// Errors name the slot, mesh, component or border.
inline Status validate_pick(const Kit& kit, const Pick& pick) {
  for (const auto& [slot, mesh] : pick) {
    if (kit.slot_index(slot) < 0) {
      std::string known;
      for (const KitSlot& s : kit.slots) known += (known.empty() ? "" : ", ") + s.name;
      return make_error(ErrorCode::InvalidArgument, "unknown slot \"" + slot + "\" (the kit has: " + known + ")");
    }
    if (kit.component_index(mesh, slot) < 0) {
      std::string known;
      for (const KitComponent& c : kit.components)
        if (c.slot == slot) known += (known.empty() ? "" : ", ") + c.mesh;
      return make_error(ErrorCode::InvalidArgument,
                        "no component of mesh \"" + mesh + "\" for slot \"" + slot + "\" (available: " + known + ")");
    }
  }
  for (const KitSlot& s : kit.slots)
    if (!s.optional && !pick.count(s.name))
      return make_error(ErrorCode::InvalidArgument, "slot \"" + s.name + "\" is not picked");
  for (const KitBorder& b : kit.borders) {
    if (!pick.count(b.slot_a) || !pick.count(b.slot_b)) continue;
    for (const std::string& slot : {b.slot_a, b.slot_b}) {
      const KitComponent& c = kit.components[kit.component_index(pick.at(slot), slot)];
      if (!has_connection(c, b.name)) {
        const std::string& other = slot == b.slot_a ? b.slot_b : b.slot_a;
        return make_error(ErrorCode::InvalidArgument, "component \"" + c.id + "\" has no cap on border \"" + b.name +
                                                          "\" (its mesh has no " + other + " there): leave slot \"" + other +
                                                          "\" empty with it, or pick another " + slot);
      }
    }
  }
  std::vector<char> filled(kit.slots.size(), 0);
  for (const auto& [slot, mesh] : pick) filled[kit.slot_index(slot)] = 1;
  if (pick.empty()) return make_error(ErrorCode::InvalidArgument, "nothing is picked");
  if (!PickRules(kit).allowed(filled, kit))
    return make_error(ErrorCode::InvalidArgument, "the picked slots do not join into one object (an empty optional slot lies between them)");
  return {};
}

// A uniformly random pick among those validate_pick accepts, deterministic (same seed, same pick
// on every platform: no std distributions): a set of filled slots with probability proportional
// to the picks it allows, then per filled slot one of the components that fit. Empty when the kit
// allows no pick.
inline Pick random_pick(const Kit& kit, std::uint64_t seed) {
  std::uint64_t state = seed * 0x9E3779B97F4A7C15ull + 0x2545F4914F6CDD1Dull;
  auto next = [&state]() {  // splitmix64
    std::uint64_t z = (state += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  };
  const PickRules rules(kit);
  auto fitting = [&](size_t s, const std::vector<char>& filled) { return rules.fitting(static_cast<int>(s), filled); };
  std::vector<std::vector<char>> sets;
  std::vector<double> weight;  // picks per set; double, since only their ratios matter
  for_each_filled_set(kit, rules, [&](const std::vector<char>& filled) {
    double ways = 1;
    for (size_t s = 0; s < kit.slots.size(); ++s)
      if (filled[s]) ways *= static_cast<double>(fitting(s, filled).size());
    if (ways > 0) { sets.push_back(filled); weight.push_back(ways); }
  });
  Pick pick;
  if (sets.empty()) return pick;
  double total = 0;
  for (double w : weight) total += w;
  double r = static_cast<double>(next() >> 11) * 0x1.0p-53 * total;
  size_t chosen = 0;
  while (chosen + 1 < sets.size() && r >= weight[chosen]) r -= weight[chosen++];
  for (size_t s = 0; s < kit.slots.size(); ++s) {
    if (!sets[chosen][s]) continue;
    const std::vector<int> choices = fitting(s, sets[chosen]);
    pick[kit.slots[s].name] = kit.components[choices[next() % choices.size()]].mesh;
  }
  return pick;
}

// Places the picked components: the root is the picked slot with the most borders (ties: slot
// order) at identity; a neighbour n across border b of a placed component c gets
// T_n = T_c · F_c,b · F_n,b⁻¹, so both border frames coincide. The borders used form a spanning
// tree of the picked slots; a border closing a cycle (§7.2) is not used (seam_gap.hpp measures it).
inline Expected<std::vector<Placement>> place_components(const Kit& kit, const Pick& pick) {
  ICOMP_TRY(validate_pick(kit, pick));
  std::vector<int> chosen(kit.slots.size(), -1);
  for (const auto& [slot, mesh] : pick) chosen[kit.slot_index(slot)] = kit.component_index(mesh, slot);
  auto frame_of = [&](int component, const std::string& border) { return connection_on(kit.components[component], border); };
  int root = -1, root_degree = -1;
  for (size_t s = 0; s < kit.slots.size(); ++s) {
    if (chosen[s] < 0) continue;
    int degree = 0;
    for (const KitBorder& b : kit.borders) degree += (b.slot_a == kit.slots[s].name || b.slot_b == kit.slots[s].name);
    if (degree > root_degree) { root = static_cast<int>(s); root_degree = degree; }
  }
  std::vector<Placement> placed;
  if (root < 0) return placed;
  std::vector<Eigen::Matrix4d> transform(kit.slots.size(), Eigen::Matrix4d::Identity());
  std::vector<int> via(kit.slots.size(), -1);
  std::vector<char> done(kit.slots.size(), 0);
  std::vector<int> queue{root};
  done[root] = 1;
  for (size_t head = 0; head < queue.size(); ++head) {
    const int s = queue[head];
    placed.push_back({chosen[s], transform[s], via[s]});
    for (const KitBorder& b : kit.borders) {
      const bool is_a = b.slot_a == kit.slots[s].name, is_b = b.slot_b == kit.slots[s].name;
      if (!is_a && !is_b) continue;
      const int n = kit.slot_index(is_a ? b.slot_b : b.slot_a);
      if (n < 0 || done[n] || chosen[n] < 0) continue;
      const KitConnection* fc = frame_of(chosen[s], b.name);
      const KitConnection* fn = frame_of(chosen[n], b.name);
      if (!fc || !fn)
        return make_error(ErrorCode::Parse, "border \"" + b.name + "\": component \"" +
                                                kit.components[fc ? chosen[n] : chosen[s]].id + "\" has no connection frame");
      transform[n] = transform[s] * fc->frame * fn->frame.inverse();
      via[n] = kit.border_index(b.name);
      done[n] = 1;
      queue.push_back(n);
    }
  }
  return placed;
}

// One mesh of all placed components, labelled by slot (label_names = the kit's slot names).
inline Expected<Mesh> assemble(const Kit& kit, const std::vector<Placement>& placed) {
  Mesh out;
  out.name = "chimera";
  for (const KitSlot& s : kit.slots) out.label_names.push_back(s.name);
  Eigen::Index nv = 0, nf = 0;
  for (const Placement& p : placed) {
    nv += kit.components[p.component].geometry.V.rows();
    nf += kit.components[p.component].geometry.F.rows();
  }
  out.V.resize(nv, 3);
  out.F.resize(nf, 3);
  out.labels.resize(nf);
  Eigen::Index v0 = 0, f0 = 0;
  for (const Placement& p : placed) {
    const KitComponent& c = kit.components[p.component];
    if (c.geometry.V.rows() == 0)
      return make_error(ErrorCode::InvalidArgument, "component \"" + c.id + "\" has no geometry loaded");
    const Eigen::Matrix3d R = p.transform.topLeftCorner<3, 3>();
    const Eigen::Vector3d t = p.transform.topRightCorner<3, 1>();
    out.V.middleRows(v0, c.geometry.V.rows()) = (c.geometry.V * R.transpose()).rowwise() + t.transpose();
    out.F.middleRows(f0, c.geometry.F.rows()) = c.geometry.F.array() + static_cast<int>(v0);
    out.labels.segment(f0, c.geometry.F.rows()).setConstant(kit.slot_index(c.slot));
    v0 += c.geometry.V.rows();
    f0 += c.geometry.F.rows();
  }
  return out;
}

// Same, placing the pick first.
inline Expected<Mesh> assemble(const Kit& kit, const Pick& pick) {
  ICOMP_TRY_ASSIGN(std::vector<Placement> placed, place_components(kit, pick));
  return assemble(kit, placed);
}

}  // namespace icomp
