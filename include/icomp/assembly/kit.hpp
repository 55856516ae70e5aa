// The kit (§6 output): slots, borders with their common loops, and one component per (mesh, slot)
// with a connection frame per border. kit.json is the hand-off between the CLI, the wasm module and
// the page; this header writes and parses it. Component geometry travels in separate files.
#pragma once

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <map>
#include <string>
#include <type_traits>
#include <vector>

#include "icomp/core/error.hpp"
#include "icomp/core/mesh.hpp"
#include "icomp/io/label_name.hpp"
#include "icomp/io/safe_file_name.hpp"

namespace icomp {

struct KitSlot {
  std::string name;      // "leg.front_left"
  std::string label;     // "leg"
  std::string instance;  // "front_left", empty for a single-patch label
  bool optional = false;
};

// The connector a border's seam holds (components/connector.hpp). kind: "prism", "peg", "pin",
// "magnet", or "" (none). size_mm: the prism's base, the peg's, pin's or magnet's diameter;
// length_mm: the pin to cut (each cap holds half) or the magnet's thickness; 0 for keyed kinds.
struct KitConnector {
  std::string kind;
  double size_mm = 0, length_mm = 0;
  // A pin's printable part (components/printed_pin.hpp) instead of cut filament: format → path
  // relative to kit.json ("pins/<border>.stl"); empty for other kinds.
  std::map<std::string, std::string> printed_pin;
};

struct KitBorder {
  std::string name;            // "head|torso"
  std::string slot_a, slot_b;  // slot_a < slot_b in slot order; the border frame's +z points into slot_b
  std::string male_slot;       // which side carries the male connector ("" for a pin, a magnet or none)
  Eigen::MatrixXd common_loop; // K by 3, border frame, millimetres
  KitConnector connector;
};

// A component's connection on one border. frame maps the border frame (common loop in the
// xy-plane, centroid at the origin, +z from slot_a into slot_b) into the component's coordinates.
struct KitConnection {
  std::string border;
  std::string role;  // "male", "female", "pin_hole", "magnet_north", "magnet_south" (the pole facing the seam) or "none"
  Eigen::Matrix4d frame = Eigen::Matrix4d::Identity();
};

struct KitComponent {
  std::string id;    // "<mesh>/<slot>"
  std::string mesh;  // source mesh name
  std::string slot;
  std::map<std::string, std::string> files;  // format ("stl", "glb", "3mf") → path relative to kit.json
  double volume_mm3 = 0;
  std::vector<KitConnection> connections;
  Mesh geometry;     // millimetres, component coordinates; not part of kit.json
  // Per face of `geometry`: the index into Kit::borders whose cap (or connector) it belongs to, or
  // −1 for the part's own surface. Filled by build_kit; empty for a kit read from files.
  Eigen::VectorXi face_border;
};

struct Kit {
  std::string name;
  // The connectors' fit clearance (mm) the components were built with (ConnectorOptions::clearance):
  // a seam may open by |clearance_mm| and still go together (seam_gap.hpp). kit.json "clearance_mm";
  // a kit.json written before it was recorded reads as ConnectorOptions' default.
  double clearance_mm = 0.15;
  std::vector<KitSlot> slots;
  std::vector<KitBorder> borders;
  std::vector<std::string> meshes;
  std::vector<KitComponent> components;

  int slot_index(const std::string& name) const {
    for (size_t i = 0; i < slots.size(); ++i)
      if (slots[i].name == name) return static_cast<int>(i);
    return -1;
  }
  int border_index(const std::string& name) const {
    for (size_t i = 0; i < borders.size(); ++i)
      if (borders[i].name == name) return static_cast<int>(i);
    return -1;
  }
  // The component of `mesh` for `slot`, or -1.
  int component_index(const std::string& mesh, const std::string& slot) const {
    for (size_t i = 0; i < components.size(); ++i)
      if (components[i].mesh == mesh && components[i].slot == slot) return static_cast<int>(i);
    return -1;
  }
};

// See count_combinations.
inline constexpr int kMaxOptionalSlots = 20;

namespace detail {

inline nlohmann::json matrix_rows_json(const Eigen::MatrixXd& M) {
  nlohmann::json rows = nlohmann::json::array();
  for (Eigen::Index i = 0; i < M.rows(); ++i) {
    nlohmann::json row = nlohmann::json::array();
    for (Eigen::Index j = 0; j < M.cols(); ++j) row.push_back(M(i, j));
    rows.push_back(row);
  }
  return rows;
}

// Reads `key` of `object` as a string; errors name the file and the JSON path.
inline Expected<std::string> json_string(const nlohmann::json& object, const char* key,
                                         const std::string& where) {
  if (!object.is_object() || !object.contains(key) || !object[key].is_string())
    return make_error(ErrorCode::Parse, where + ": missing string \"" + key + "\"");
  return object[key].get<std::string>();
}

}  // namespace detail

inline nlohmann::json connector_json(const KitConnector& c) {
  nlohmann::json out = {{"kind", c.kind}, {"size_mm", c.size_mm}, {"length_mm", c.length_mm}};
  if (!c.printed_pin.empty()) {
    nlohmann::json files = nlohmann::json::object();
    for (const auto& [format, path] : c.printed_pin) files[format] = path;
    out["printed_pin"] = files;
  }
  return out;
}

inline nlohmann::json kit_manifest_json(const Kit& kit) {
  using nlohmann::json;
  json slots = json::array(), borders = json::array(), components = json::array();
  for (const KitSlot& s : kit.slots)
    slots.push_back({{"name", s.name}, {"label", s.label}, {"instance", s.instance}, {"optional", s.optional}});
  for (const KitBorder& b : kit.borders)
    borders.push_back({{"name", b.name}, {"slot_a", b.slot_a}, {"slot_b", b.slot_b}, {"male_slot", b.male_slot},
                       {"connector", b.connector.kind.empty() ? json(nullptr) : connector_json(b.connector)},
                       {"common_loop", detail::matrix_rows_json(b.common_loop)}});
  for (const KitComponent& c : kit.components) {
    json connections = json::array();
    for (const KitConnection& k : c.connections) {
      json frame = json::array();
      for (int j = 0; j < 4; ++j)
        for (int i = 0; i < 4; ++i) frame.push_back(k.frame(i, j));  // column-major, as three.js reads it
      connections.push_back({{"border", k.border}, {"role", k.role}, {"frame", frame}});
    }
    json files = json::object();
    for (const auto& [format, path] : c.files) files[format] = path;
    components.push_back({{"id", c.id}, {"mesh", c.mesh}, {"slot", c.slot}, {"files", files},
                          {"volume_mm3", c.volume_mm3}, {"connections", connections}});
  }
  json meshes = json::array();
  for (const std::string& m : kit.meshes) meshes.push_back({{"name", m}});
  return {{"format", "icomp-kit"}, {"version", 1}, {"units", "mm"}, {"name", kit.name},
          {"clearance_mm", kit.clearance_mm}, {"slots", slots}, {"borders", borders}, {"meshes", meshes}, {"components", components}};
}

// Parses kit.json (without component geometry). `filename` names the file in errors.
inline Expected<Kit> parse_kit_manifest(const std::string& text, const std::string& filename) {
  using nlohmann::json;
  const json j = json::parse(text, nullptr, false);
  if (j.is_discarded() || !j.is_object())
    return make_error(ErrorCode::Parse, filename + ": not a JSON object");
  if (!j.contains("format") || j["format"] != "icomp-kit")
    return make_error(ErrorCode::Parse, filename + ": \"format\" is not \"icomp-kit\"");
  if (!j.contains("version") || j["version"] != 1)
    return make_error(ErrorCode::Parse, filename + ": unsupported kit version (this icomp reads version 1)");
  Kit kit;
  if (j.contains("name") && j["name"].is_string()) kit.name = j["name"].get<std::string>();
  if (j.contains("clearance_mm")) {
    if (!j["clearance_mm"].is_number() || !std::isfinite(j["clearance_mm"].get<double>()))
      return make_error(ErrorCode::Parse, filename + ": \"clearance_mm\" is not a number");
    kit.clearance_mm = j["clearance_mm"].get<double>();
  }
  auto array = [&](const char* key) -> const json* {
    return j.contains(key) && j[key].is_array() ? &j[key] : nullptr;
  };
  const json* slots = array("slots");
  const json* borders = array("borders");
  const json* meshes = array("meshes");
  const json* components = array("components");
  if (!slots || !borders || !meshes || !components)
    return make_error(ErrorCode::Parse, filename + ": needs arrays \"slots\", \"borders\", \"meshes\", \"components\"");
  for (size_t i = 0; i < slots->size(); ++i) {
    const json& s = (*slots)[i];
    const std::string where = filename + ": slots[" + std::to_string(i) + "]";
    KitSlot slot;
    ICOMP_TRY_ASSIGN(slot.name, detail::json_string(s, "name", where));
    ICOMP_TRY_ASSIGN(slot.label, detail::json_string(s, "label", where));
    ICOMP_TRY_ASSIGN(slot.instance, detail::json_string(s, "instance", where));
    slot.optional = s.contains("optional") && s["optional"].is_boolean() && s["optional"].get<bool>();
    kit.slots.push_back(slot);
  }
  if (std::count_if(kit.slots.begin(), kit.slots.end(), [](const KitSlot& s) { return s.optional; }) > kMaxOptionalSlots)
    return make_error(ErrorCode::Parse, filename + ": more than " + std::to_string(kMaxOptionalSlots) +
                                            " optional slots (the combinations could not be counted)");
  for (size_t i = 0; i < borders->size(); ++i) {
    const json& b = (*borders)[i];
    const std::string where = filename + ": borders[" + std::to_string(i) + "]";
    KitBorder border;
    ICOMP_TRY_ASSIGN(border.name, detail::json_string(b, "name", where));
    ICOMP_TRY_ASSIGN(border.slot_a, detail::json_string(b, "slot_a", where));
    ICOMP_TRY_ASSIGN(border.slot_b, detail::json_string(b, "slot_b", where));
    ICOMP_TRY_ASSIGN(border.male_slot, detail::json_string(b, "male_slot", where));
    if (kit.slot_index(border.slot_a) < 0 || kit.slot_index(border.slot_b) < 0)
      return make_error(ErrorCode::Parse, where + ": names a slot the kit does not list");
    // A kit.json from before connector kinds has none: its connectors were prisms.
    if (!b.contains("connector")) {
      if (!border.male_slot.empty()) border.connector.kind = "prism";
    } else if (!b["connector"].is_null()) {
      const json& c = b["connector"];
      ICOMP_TRY_ASSIGN(border.connector.kind, detail::json_string(c, "kind", where + ".connector"));
      if (border.connector.kind != "prism" && border.connector.kind != "peg" && border.connector.kind != "pin" &&
          border.connector.kind != "magnet")
        return make_error(ErrorCode::Parse, where + ".connector: kind \"" + shown_name(border.connector.kind) +
                                                "\" is not prism, peg, pin or magnet");
      for (const char* key : {"size_mm", "length_mm"}) {
        if (!c.contains(key) || !c[key].is_number() || !(c[key].get<double>() >= 0) || !std::isfinite(c[key].get<double>()))
          return make_error(ErrorCode::Parse, where + ".connector: \"" + key + "\" must be a number ≥ 0");
      }
      border.connector.size_mm = c["size_mm"].get<double>();
      border.connector.length_mm = c["length_mm"].get<double>();
      if (c.contains("printed_pin")) {
        const json& files = c["printed_pin"];
        if (!files.is_object()) return make_error(ErrorCode::Parse, where + ".connector: \"printed_pin\" must map formats to files");
        for (auto f = files.begin(); f != files.end(); ++f) {
          if (!f.value().is_string() || !is_contained_relative_path(f.value().get<std::string>()))
            return make_error(ErrorCode::Parse, where + ".connector.printed_pin: \"" + shown_name(f.key()) +
                                                    "\" must name a file inside the kit folder");
          border.connector.printed_pin[f.key()] = f.value().get<std::string>();
        }
      }
    }
    if (b.contains("common_loop") && b["common_loop"].is_array()) {
      const json& loop = b["common_loop"];
      border.common_loop.resize(static_cast<Eigen::Index>(loop.size()), 3);
      for (size_t k = 0; k < loop.size(); ++k) {
        if (!loop[k].is_array() || loop[k].size() != 3)
          return make_error(ErrorCode::Parse, where + ": common_loop[" + std::to_string(k) + "] is not [x, y, z]");
        for (int c = 0; c < 3; ++c) {
          if (!loop[k][c].is_number())
            return make_error(ErrorCode::Parse, where + ": common_loop[" + std::to_string(k) + "] is not numeric");
          border.common_loop(static_cast<Eigen::Index>(k), c) = loop[k][c].get<double>();
        }
      }
    }
    kit.borders.push_back(border);
  }
  for (size_t i = 0; i < meshes->size(); ++i) {
    std::string name;
    ICOMP_TRY_ASSIGN(name, detail::json_string((*meshes)[i], "name", filename + ": meshes[" + std::to_string(i) + "]"));
    kit.meshes.push_back(name);
  }
  for (size_t i = 0; i < components->size(); ++i) {
    const json& c = (*components)[i];
    const std::string where = filename + ": components[" + std::to_string(i) + "]";
    KitComponent component;
    ICOMP_TRY_ASSIGN(component.id, detail::json_string(c, "id", where));
    ICOMP_TRY_ASSIGN(component.mesh, detail::json_string(c, "mesh", where));
    ICOMP_TRY_ASSIGN(component.slot, detail::json_string(c, "slot", where));
    if (kit.slot_index(component.slot) < 0)
      return make_error(ErrorCode::Parse, where + ": unknown slot \"" + component.slot + "\"");
    if (c.contains("volume_mm3") && c["volume_mm3"].is_number()) component.volume_mm3 = c["volume_mm3"].get<double>();
    if (c.contains("files") && c["files"].is_object())
      for (auto it = c["files"].begin(); it != c["files"].end(); ++it)
        if (it.value().is_string()) component.files[it.key()] = it.value().get<std::string>();
    if (c.contains("connections") && c["connections"].is_array()) {
      for (size_t k = 0; k < c["connections"].size(); ++k) {
        const json& cj = c["connections"][k];
        const std::string cw = where + ".connections[" + std::to_string(k) + "]";
        KitConnection connection;
        ICOMP_TRY_ASSIGN(connection.border, detail::json_string(cj, "border", cw));
        ICOMP_TRY_ASSIGN(connection.role, detail::json_string(cj, "role", cw));
        if (kit.border_index(connection.border) < 0)
          return make_error(ErrorCode::Parse, cw + ": unknown border \"" + connection.border + "\"");
        if (!cj.contains("frame") || !cj["frame"].is_array() || cj["frame"].size() != 16)
          return make_error(ErrorCode::Parse, cw + ": \"frame\" must be 16 numbers");
        for (int n = 0; n < 16; ++n) {
          if (!cj["frame"][n].is_number()) return make_error(ErrorCode::Parse, cw + ": \"frame\" must be 16 numbers");
          connection.frame(n % 4, n / 4) = cj["frame"][n].get<double>();
        }
        component.connections.push_back(connection);
      }
    }
    kit.components.push_back(std::move(component));
  }
  return kit;
}

// Whether component `c` of the kit carries a connection frame (a cap) on `border`.
// The component's connection on `border`, or null.
inline const KitConnection* connection_on(const KitComponent& c, const std::string& border) {
  for (const KitConnection& k : c.connections)
    if (k.border == border) return &k;
  return nullptr;
}

inline bool has_connection(const KitComponent& c, const std::string& border) { return connection_on(c, border) != nullptr; }

// Per component, the first border of its slot it has no frame on while the slot across is not
// optional (empty: the component can be picked).
inline std::vector<std::string> missing_required_frames(const Kit& kit) {
  std::vector<std::string> out;
  for (const KitComponent& c : kit.components) {
    out.emplace_back();
    for (const KitBorder& b : kit.borders) {
      if (b.slot_a != c.slot && b.slot_b != c.slot) continue;
      const std::string& other = b.slot_a == c.slot ? b.slot_b : b.slot_a;
      if (!kit.slots[kit.slot_index(other)].optional && !has_connection(c, b.name)) { out.back() = b.name; break; }
    }
  }
  return out;
}

// Which picks assemble. A pick fills every non-optional slot and any optional ones; the filled
// slots are connected through the kit's borders; across every border between two filled slots
// both components carry a frame. A component may lack a frame only on a border to an optional
// slot (a torso from an animal without a tail has no tail cap): that slot then stays empty.
//
// A frame belongs to one component, so for a fixed set S of filled slots the choices are
// independent: the number of picks is Σ_S Π_{s∈S} #(components of s with a frame on every border
// from s into S), over the connected sets S holding every non-optional slot. Kits have few
// optional slots (at most kMaxOptionalSlots: kit.json's reader and the build enforce it); the sum
// runs over their subsets.
struct PickRules {
  std::vector<std::vector<int>> adjacent;         // per slot, the slots it shares a border with
  std::vector<int> slot_of;                       // per component, its slot's index (-1: unknown)
  std::vector<std::vector<int>> must_stay_empty;  // per component, neighbour slots it has no frame for
  std::vector<int> optional;                      // the optional slots' indices

  explicit PickRules(const Kit& kit) : adjacent(kit.slots.size()) {
    for (size_t s = 0; s < kit.slots.size(); ++s)
      if (kit.slots[s].optional) optional.push_back(static_cast<int>(s));
    for (const KitBorder& b : kit.borders) {
      const int a = kit.slot_index(b.slot_a), d = kit.slot_index(b.slot_b);
      if (a < 0 || d < 0) continue;
      adjacent[a].push_back(d);
      adjacent[d].push_back(a);
    }
    for (const KitComponent& c : kit.components) {
      slot_of.push_back(kit.slot_index(c.slot));
      must_stay_empty.emplace_back();
      for (const KitBorder& b : kit.borders) {
        const bool is_a = b.slot_a == c.slot, is_b = b.slot_b == c.slot;
        if ((is_a || is_b) && !has_connection(c, b.name)) must_stay_empty.back().push_back(kit.slot_index(is_a ? b.slot_b : b.slot_a));
      }
    }
  }
  // Whether component i fits when the slots in `filled` are filled.
  bool fits(size_t i, const std::vector<char>& filled) const {
    for (int n : must_stay_empty[i])
      if (n >= 0 && filled[n]) return false;
    return true;
  }
  // The components of slot s that fit when the slots in `filled` are filled.
  std::vector<int> fitting(int s, const std::vector<char>& filled) const {
    std::vector<int> out;
    for (size_t i = 0; i < slot_of.size(); ++i)
      if (slot_of[i] == s && fits(i, filled)) out.push_back(static_cast<int>(i));
    return out;
  }
  // Whether the filled slots are connected and hold every non-optional slot.
  bool allowed(const std::vector<char>& filled, const Kit& kit) const {
    const int ns = static_cast<int>(filled.size());
    int first = -1, count = 0;
    for (int s = 0; s < ns; ++s) {
      if (!filled[s] && !kit.slots[s].optional) return false;
      if (filled[s]) { count++; if (first < 0) first = s; }
    }
    if (first < 0) return false;
    std::vector<char> reached(ns, 0);
    std::vector<int> queue{first};
    reached[first] = 1;
    for (size_t q = 0; q < queue.size(); ++q)
      for (int n : adjacent[queue[q]])
        if (filled[n] && !reached[n]) { reached[n] = 1; queue.push_back(n); }
    return static_cast<int>(queue.size()) == count;
  }
};

// Calls visit(filled) for every set of filled slots the kit allows (filled[s] = 1).
template <class Visit>
void for_each_filled_set(const Kit& kit, const PickRules& rules, Visit&& visit) {
  const size_t k = std::min<size_t>(rules.optional.size(), kMaxOptionalSlots);
  std::vector<char> filled(kit.slots.size());
  for (std::uint64_t mask = 0; mask < (std::uint64_t{1} << k); ++mask) {
    for (size_t s = 0; s < kit.slots.size(); ++s) filled[s] = !kit.slots[s].optional;
    for (size_t i = 0; i < k; ++i) filled[rules.optional[i]] = (mask >> i) & 1;
    if (rules.allowed(filled, kit)) visit(filled);
  }
}

namespace kit_detail {

// Σ over the allowed filled sets of Π over filled slots of the fitting components, in T: an
// unsigned count saturates at its largest value rather than overflowing, a double rounds.
template <class T>
T count_picks(const Kit& kit) {
  constexpr T most = std::numeric_limits<T>::max();
  const PickRules rules(kit);
  T total = 0;
  for_each_filled_set(kit, rules, [&](const std::vector<char>& filled) {
    T ways = 1;
    for (size_t s = 0; s < kit.slots.size(); ++s) {
      if (!filled[s]) continue;
      const T choices = static_cast<T>(rules.fitting(static_cast<int>(s), filled).size());
      ways = std::is_integral_v<T> && choices != 0 && ways > most / choices ? most : ways * choices;
    }
    total = std::is_integral_v<T> && total > most - ways ? most : total + ways;
  });
  return total;
}

}  // namespace kit_detail

// How many distinct objects the kit assembles: exactly the number of picks validate_pick accepts.
// Saturates at UINT64_MAX rather than overflowing.
inline std::uint64_t count_combinations(const Kit& kit) { return kit_detail::count_picks<std::uint64_t>(kit); }

// The same as a double, exact up to 2^53 and rounded beyond: what reports print, where the exact
// count saturates (96 creatures in 10 slots make 96^10 ≈ 6.6e19).
inline double combination_count(const Kit& kit) { return kit_detail::count_picks<double>(kit); }

// Why the kit cannot be written, or empty: a non-optional slot without a component, more optional
// slots than can be counted, or no pick that assembles (kit_invariants.hpp; the collection checks
// its predicted kit the same way).
inline std::string kit_invariant_problem(const Kit& kit) {
  int optional = 0;
  for (const KitSlot& s : kit.slots) {
    optional += s.optional;
    if (!s.optional && std::none_of(kit.components.begin(), kit.components.end(), [&](const KitComponent& c) { return c.slot == s.name; }))
      return "no mesh gives slot " + s.name + " with a loop on each of its borders";
  }
  if (optional > kMaxOptionalSlots)
    return std::to_string(optional) + " optional slots; a kit can count its combinations with at most " +
           std::to_string(kMaxOptionalSlots);
  if (count_combinations(kit) == 0) return "no pick of the kit's components assembles";
  return {};
}

}  // namespace icomp
