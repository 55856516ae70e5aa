// Sibling interference, once for the whole kit (#35): two slots sharing a neighbour (tail and back
// leg on the torso) are placed relative to each other by the neighbour's frames alone, so whether
// their components pass through each other depends on three components only — the neighbour's
// and the two siblings'. The table holds every such triple that interferes; a pick's sibling
// verdict is then a lookup, and the share of the kit's combinations free of sibling interference
// is counted exactly from it.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <map>
#include <set>
#include <string>
#include <vector>

#include "icomp/assembly/assemble.hpp"
#include "icomp/assembly/interference.hpp"
#include "icomp/assembly/kit.hpp"
#include "icomp/core/parallel.hpp"
#include "icomp/spatial/aabb_tree.hpp"

namespace icomp {

// Slots `a` and `b` (a < b) both sharing a border with `hub`.
struct SiblingPair {
  int hub = -1, a = -1, b = -1;
  std::string hub_border_a, hub_border_b;
};

struct SiblingTable {
  std::vector<SiblingPair> pairs;
  // Per pair, the interfering (hub component, a component, b component), sorted.
  std::vector<std::vector<std::array<int, 3>>> interfering;
  std::int64_t triples = 0;            // every (hub, a, b) component triple of every pair
  std::int64_t boxes_overlapping = 0;  // of those, the ones whose placed boxes overlap (measured)
};

inline std::vector<SiblingPair> sibling_pairs(const Kit& kit) {
  std::vector<std::vector<std::pair<int, std::string>>> neighbours(kit.slots.size());
  for (const KitBorder& b : kit.borders) {
    const int a = kit.slot_index(b.slot_a), d = kit.slot_index(b.slot_b);
    if (a < 0 || d < 0) continue;
    neighbours[static_cast<size_t>(a)].emplace_back(d, b.name);
    neighbours[static_cast<size_t>(d)].emplace_back(a, b.name);
  }
  std::vector<SiblingPair> out;
  for (size_t h = 0; h < neighbours.size(); ++h) {
    std::vector<std::pair<int, std::string>> n = neighbours[h];
    std::sort(n.begin(), n.end());
    for (size_t i = 0; i < n.size(); ++i)
      for (size_t j = i + 1; j < n.size(); ++j)
        if (n[i].first != n[j].first) out.push_back({static_cast<int>(h), n[i].first, n[j].first, n[i].second, n[j].second});
  }
  return out;
}

namespace sibling_detail {

// The kit's components as solids to place on a hub and measure: one AABB tree and box each.
struct SiblingMeter {
  const Kit& kit;
  OverlapOptions options;
  std::vector<TriangleTree> trees;
  std::vector<Eigen::AlignedBox3d> boxes;

  SiblingMeter(const Kit& k, OverlapOptions o) : kit(k), options(o) {
    options.verdict_only = true;
    trees.reserve(kit.components.size());
    for (const KitComponent& c : kit.components) {
      trees.emplace_back(c.geometry.V, c.geometry.F);
      boxes.push_back(interference_detail::local_box(c.geometry));
    }
  }
  std::vector<int> of_slot(int s) const {
    std::vector<int> out;
    for (size_t k = 0; k < kit.components.size(); ++k)
      if (kit.slot_index(kit.components[k].slot) == s) out.push_back(static_cast<int>(k));
    return out;
  }
  // Component `sibling` placed on `hub` (at identity) across border `name`: T = F_hub · F_sibling⁻¹;
  // false when either has no frame there.
  bool placed_on(int hub, int sibling, const std::string& name, PlacedSolid& out) const {
    const KitConnection* h = connection_on(kit.components[static_cast<size_t>(hub)], name);
    const KitConnection* s = connection_on(kit.components[static_cast<size_t>(sibling)], name);
    if (!h || !s) return false;
    out = {&kit.components[static_cast<size_t>(sibling)].geometry, &trees[static_cast<size_t>(sibling)], h->frame * s->frame.inverse(),
           boxes[static_cast<size_t>(sibling)]};
    return true;
  }
  // Whether two placed siblings interfere; `overlapping` counts the pairs whose boxes overlap (the
  // ones measured: boxes apart cannot interfere).
  bool interferes(const PlacedSolid& A, const PlacedSolid& B, std::int64_t& overlapping) const {
    if (interference_detail::placed_box(A).intersection(interference_detail::placed_box(B)).isEmpty()) return false;
    ++overlapping;
    return solid_overlap(A, B, options).interferes;
  }
};

}  // namespace sibling_detail

// Every (hub, a, b) component triple of every sibling pair, without measuring any: what
// sibling_table would measure.
inline std::int64_t sibling_triple_count(const Kit& kit) {
  std::vector<std::int64_t> per_slot(kit.slots.size(), 0);
  for (const KitComponent& c : kit.components)
    if (const int s = kit.slot_index(c.slot); s >= 0) ++per_slot[static_cast<size_t>(s)];
  std::int64_t n = 0;
  for (const SiblingPair& p : sibling_pairs(kit))
    n += per_slot[static_cast<size_t>(p.hub)] * per_slot[static_cast<size_t>(p.a)] * per_slot[static_cast<size_t>(p.b)];
  return n;
}

// Every sibling pair's triples measured with solid_overlap (our AABB tree's line crossings); a
// triple whose placed boxes do not overlap cannot interfere and is not measured. Pairs are spread
// over `threads`; the table is the same for any count.
inline SiblingTable sibling_table(const Kit& kit, OverlapOptions options = {}, int threads = 1) {
  const sibling_detail::SiblingMeter meter(kit, options);
  SiblingTable table;
  table.pairs = sibling_pairs(kit);
  table.interfering.resize(table.pairs.size());
  std::vector<std::int64_t> triples(table.pairs.size(), 0), overlapping(table.pairs.size(), 0);
  parallel_for(static_cast<int>(table.pairs.size()), threads, [&](int p) {
    const SiblingPair& pair = table.pairs[static_cast<size_t>(p)];
    const std::vector<int> hubs = meter.of_slot(pair.hub), as = meter.of_slot(pair.a), bs = meter.of_slot(pair.b);
    for (int h : hubs) {
      std::vector<std::pair<int, PlacedSolid>> placed_a, placed_b;
      PlacedSolid placed;
      for (int a : as)
        if (meter.placed_on(h, a, pair.hub_border_a, placed)) placed_a.emplace_back(a, placed);
      for (int b : bs)
        if (meter.placed_on(h, b, pair.hub_border_b, placed)) placed_b.emplace_back(b, placed);
      for (const auto& [a, A] : placed_a)
        for (const auto& [b, B] : placed_b) {
          ++triples[static_cast<size_t>(p)];
          if (meter.interferes(A, B, overlapping[static_cast<size_t>(p)])) table.interfering[static_cast<size_t>(p)].push_back({h, a, b});
        }
    }
  });
  for (size_t p = 0; p < table.pairs.size(); ++p) {
    table.triples += triples[p];
    table.boxes_overlapping += overlapping[p];
    std::sort(table.interfering[p].begin(), table.interfering[p].end());
  }
  return table;
}

// The (hub, a, b) components a pick puts in the pair's slots (component_of_slot: -1 for an empty
// slot); false when one of them is empty.
inline bool sibling_key(const SiblingPair& pair, const std::vector<int>& component_of_slot, std::array<int, 3>& key) {
  key = {component_of_slot[static_cast<size_t>(pair.hub)], component_of_slot[static_cast<size_t>(pair.a)],
         component_of_slot[static_cast<size_t>(pair.b)]};
  return key[0] >= 0 && key[1] >= 0 && key[2] >= 0;
}

// Whether the pick (the component in each slot, -1 for an empty one) has two siblings passing
// through each other.
inline bool has_sibling_interference(const SiblingTable& table, const std::vector<int>& component_of_slot) {
  for (size_t p = 0; p < table.pairs.size(); ++p) {
    std::array<int, 3> key;
    if (!sibling_key(table.pairs[p], component_of_slot, key)) continue;
    if (std::binary_search(table.interfering[p].begin(), table.interfering[p].end(), key)) return true;
  }
  return false;
}

struct SiblingShare {
  double combinations = 0;  // the kit's combinations (combination_count)
  double clear = 0;         // of them, the ones without sibling interference
  bool exact = false;       // false: the count gave up after max_visits (clear is then 0), or it is estimated
  int samples = 0;          // > 0: clear estimated from that many random picks (sampled_sibling_share)
  double standard_error = 0;  // of the estimated share, √(p(1 − p)/samples)
};

namespace sibling_detail {

// The count for one set of filled slots whose slot graph is a tree: rooted at its first slot,
// W_c(x_c, x_p) is the number of ways to fill c's subtree given c's and its parent's components,
// summed over the children's components (a depth-first search that stops at the first sibling
// pair through c interfering: the parent counts as one of c's siblings' neighbours). −1 when the
// search passes `budget` steps.
inline double count_tree(const Kit& kit, const SiblingTable& table, const PickRules& rules, const std::vector<char>& filled,
                         const std::vector<std::vector<int>>& parent_children, const std::vector<int>& parent, int root,
                         std::int64_t& budget) {
  const size_t ns = kit.slots.size();
  std::vector<std::vector<int>> domain(ns);
  for (size_t s = 0; s < ns; ++s)
    if (filled[s]) domain[s] = rules.fitting(static_cast<int>(s), filled);
  // pair_of[hub][x][y]: the sibling pair of slots x and y through hub, or -1.
  std::vector<std::vector<std::vector<int>>> pair_of(ns, std::vector<std::vector<int>>(ns, std::vector<int>(ns, -1)));
  for (size_t p = 0; p < table.pairs.size(); ++p) {
    const SiblingPair& q = table.pairs[p];
    if (table.interfering[p].empty()) continue;
    pair_of[q.hub][q.a][q.b] = pair_of[q.hub][q.b][q.a] = static_cast<int>(p);
  }
  auto interferes = [&](int hub, int hub_c, int x, int cx, int y, int cy) {
    const int p = pair_of[hub][x][y];
    if (p < 0) return false;
    const SiblingPair& q = table.pairs[static_cast<size_t>(p)];
    const std::array<int, 3> key{hub_c, q.a == x ? cx : cy, q.a == x ? cy : cx};
    return std::binary_search(table.interfering[static_cast<size_t>(p)].begin(), table.interfering[static_cast<size_t>(p)].end(), key);
  };
  // Slots in breadth-first order from the root; W filled from the leaves up.
  std::vector<int> order{root};
  for (size_t i = 0; i < order.size(); ++i)
    for (int g : parent_children[static_cast<size_t>(order[i])]) order.push_back(g);
  std::vector<std::vector<double>> W(ns);  // W[c][i * |D_parent| + j]
  for (size_t k = order.size(); k-- > 0;) {
    const int c = order[k], p = parent[static_cast<size_t>(c)];
    // Children in no interfering pair through c (with a sibling or with c's parent) only multiply
    // the count: the search runs over the others.
    std::vector<int> children, free_children;
    for (int g : parent_children[static_cast<size_t>(c)]) {
      bool involved = p >= 0 && pair_of[c][g][p] >= 0;
      for (int x : parent_children[static_cast<size_t>(c)]) involved = involved || pair_of[c][g][x] >= 0;
      (involved ? children : free_children).push_back(g);
    }
    const std::vector<int> none{-1};
    const std::vector<int>& parent_domain = p >= 0 ? domain[static_cast<size_t>(p)] : none;
    W[static_cast<size_t>(c)].assign(domain[static_cast<size_t>(c)].size() * parent_domain.size(), 0);
    std::vector<int> chosen(children.size(), -1);
    for (size_t i = 0; i < domain[static_cast<size_t>(c)].size(); ++i) {
      const int xc = domain[static_cast<size_t>(c)][i];
      for (size_t j = 0; j < parent_domain.size(); ++j) {
        const int xp = parent_domain[j];
        double total = 0;
        auto visit = [&](auto&& self, size_t d, double weight) -> void {
          if (budget < 0) return;
          if (d == children.size()) {
            total += weight;
            return;
          }
          const int g = children[d];
          const std::vector<int>& dg = domain[static_cast<size_t>(g)];
          for (size_t v = 0; v < dg.size(); ++v) {
            if (--budget < 0) return;
            const double w = W[static_cast<size_t>(g)][v * domain[static_cast<size_t>(c)].size() + i];
            if (w == 0) continue;
            bool ok = !(p >= 0 && interferes(c, xc, p, xp, g, dg[v]));
            for (size_t e = 0; e < d && ok; ++e)
              ok = !interferes(c, xc, children[e], chosen[e], g, dg[v]);
            if (!ok) continue;
            chosen[d] = dg[v];
            self(self, d + 1, weight * w);
          }
        };
        double free_ways = 1;
        for (int g : free_children) {
          double sum = 0;
          for (size_t v = 0; v < domain[static_cast<size_t>(g)].size(); ++v)
            sum += W[static_cast<size_t>(g)][v * domain[static_cast<size_t>(c)].size() + i];
          free_ways *= sum;
        }
        if (free_ways > 0) visit(visit, 0, free_ways);
        if (budget < 0) return -1;
        W[static_cast<size_t>(c)][i * parent_domain.size() + j] = total;
      }
    }
  }
  double sum = 0;
  for (double w : W[static_cast<size_t>(root)]) sum += w;
  return sum;
}

// The count for one set of filled slots, pick by pick over the slots taking part in an
// interfering triple (the others only multiply it): for a slot graph with cycles. −1 past `budget`.
inline double count_picks_one_by_one(const Kit& kit, const SiblingTable& table, const PickRules& rules,
                                     const std::vector<char>& filled, std::int64_t& budget) {
  const size_t ns = kit.slots.size();
  std::vector<char> involved(ns, 0);
  for (size_t p = 0; p < table.pairs.size(); ++p)
    if (!table.interfering[p].empty()) involved[table.pairs[p].hub] = involved[table.pairs[p].a] = involved[table.pairs[p].b] = 1;
  double free_ways = 1;
  std::vector<int> order;
  std::vector<std::vector<int>> domain(ns);
  for (size_t s = 0; s < ns; ++s) {
    if (!filled[s]) continue;
    domain[s] = rules.fitting(static_cast<int>(s), filled);
    if (involved[s]) order.push_back(static_cast<int>(s));
    else free_ways *= static_cast<double>(domain[s].size());
  }
  // The pairs to check once the depth-th slot of `order` is assigned: those it completes.
  std::vector<int> depth_of(ns, -1);
  for (size_t d = 0; d < order.size(); ++d) depth_of[static_cast<size_t>(order[d])] = static_cast<int>(d);
  std::vector<std::vector<size_t>> completes(order.size());
  for (size_t p = 0; p < table.pairs.size(); ++p) {
    const SiblingPair& pair = table.pairs[p];
    if (table.interfering[p].empty() || !filled[pair.hub] || !filled[pair.a] || !filled[pair.b]) continue;
    completes[static_cast<size_t>(std::max({depth_of[pair.hub], depth_of[pair.a], depth_of[pair.b]}))].push_back(p);
  }
  std::vector<int> pick(ns, -1);
  double ways = 0;
  auto visit = [&](auto&& self, size_t d) -> void {
    if (budget < 0) return;
    if (d == order.size()) {
      ways += 1;
      return;
    }
    for (int c : domain[static_cast<size_t>(order[d])]) {
      if (--budget < 0) return;
      pick[static_cast<size_t>(order[d])] = c;
      bool ok = true;
      for (size_t p : completes[d]) {
        const SiblingPair& pair = table.pairs[p];
        const std::array<int, 3> key{pick[static_cast<size_t>(pair.hub)], pick[static_cast<size_t>(pair.a)], pick[static_cast<size_t>(pair.b)]};
        if (std::binary_search(table.interfering[p].begin(), table.interfering[p].end(), key)) {
          ok = false;
          break;
        }
      }
      if (ok) self(self, d + 1);
    }
    pick[static_cast<size_t>(order[d])] = -1;
  };
  visit(visit, 0);
  return budget < 0 ? -1 : ways * free_ways;
}

}  // namespace sibling_detail

// Counted over every set of filled slots the kit allows (kit.hpp, PickRules), each pick's slots
// filled with the components that fit there. Where the filled slots form a tree (the slot graph
// without a cycle), by the tree's dynamic programme (count_tree); else pick by pick. Exact either
// way; max_visits bounds the steps, past which it gives up.
inline SiblingShare sibling_share(const Kit& kit, const SiblingTable& table, std::int64_t max_visits = 200000000) {
  SiblingShare out;
  out.combinations = combination_count(kit);
  const PickRules rules(kit);
  const size_t ns = kit.slots.size();
  std::int64_t budget = max_visits;
  double clear = 0;
  for_each_filled_set(kit, rules, [&](const std::vector<char>& filled) {
    if (budget < 0) return;
    // A spanning tree of the filled slots from the first; an edge outside it is a cycle.
    int root = -1, edges = 0, nodes = 0;
    for (size_t s = 0; s < ns; ++s)
      if (filled[s]) {
        ++nodes;
        if (root < 0) root = static_cast<int>(s);
        for (int n : rules.adjacent[s]) edges += filled[static_cast<size_t>(n)] && n > static_cast<int>(s);
      }
    std::vector<std::vector<int>> children(ns);
    std::vector<int> parent(ns, -1);
    std::vector<char> seen(ns, 0);
    std::vector<int> queue{root};
    seen[static_cast<size_t>(root)] = 1;
    for (size_t i = 0; i < queue.size(); ++i)
      for (int n : rules.adjacent[static_cast<size_t>(queue[i])])
        if (filled[static_cast<size_t>(n)] && !seen[static_cast<size_t>(n)]) {
          seen[static_cast<size_t>(n)] = 1;
          parent[static_cast<size_t>(n)] = queue[i];
          children[static_cast<size_t>(queue[i])].push_back(n);
          queue.push_back(n);
        }
    double ways = -1;
    if (edges == nodes - 1) ways = sibling_detail::count_tree(kit, table, rules, filled, children, parent, root, budget);
    else ways = sibling_detail::count_picks_one_by_one(kit, table, rules, filled, budget);
    if (ways < 0) budget = -1;
    else clear += ways;
  });
  out.exact = budget >= 0;
  out.clear = out.exact ? clear : 0;
  return out;
}

// For a kit with more triples than measuring them all is worth (a collection of a hundred has
// millions): the share estimated from `samples` random picks (random_pick, seeds seed … seed +
// samples − 1), each pick's sibling triples measured as sibling_table measures them, each triple
// once. The table returned holds the pairs, the triples met and measured, and the interfering ones
// among them; `share` is the estimate (exact false, samples and standard_error set).
inline SiblingTable sampled_sibling_table(const Kit& kit, int samples, std::uint64_t seed, SiblingShare& share,
                                          OverlapOptions options = {}) {
  const sibling_detail::SiblingMeter meter(kit, options);
  SiblingTable table;
  table.pairs = sibling_pairs(kit);
  table.interfering.resize(table.pairs.size());
  std::vector<std::map<std::array<int, 3>, bool>> verdicts(table.pairs.size());
  share = {};
  share.combinations = combination_count(kit);
  int clear = 0;
  for (int i = 0; i < samples; ++i) {
    const Pick pick = random_pick(kit, seed + static_cast<std::uint64_t>(i));
    std::vector<int> component_of_slot(kit.slots.size(), -1);
    for (const auto& [slot, mesh] : pick) component_of_slot[static_cast<size_t>(kit.slot_index(slot))] = kit.component_index(mesh, slot);
    bool interferes = false;
    for (size_t p = 0; p < table.pairs.size(); ++p) {
      const SiblingPair& pair = table.pairs[p];
      std::array<int, 3> key;
      if (!sibling_key(pair, component_of_slot, key)) continue;
      auto [it, fresh] = verdicts[p].try_emplace(key, false);
      if (fresh) {
        ++table.triples;
        PlacedSolid A, B;
        it->second = meter.placed_on(key[0], key[1], pair.hub_border_a, A) && meter.placed_on(key[0], key[2], pair.hub_border_b, B) &&
                     meter.interferes(A, B, table.boxes_overlapping);
        if (it->second) table.interfering[p].push_back(key);
      }
      interferes = interferes || it->second;
    }
    clear += interferes ? 0 : 1;
  }
  for (auto& entries : table.interfering) std::sort(entries.begin(), entries.end());
  share.samples = samples;
  if (samples > 0) {
    const double free_share = static_cast<double>(clear) / samples;
    share.clear = free_share * share.combinations;
    share.standard_error = std::sqrt(free_share * (1 - free_share) / samples);
  }
  return table;
}

}  // namespace icomp
