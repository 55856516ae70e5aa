// The collection manifest (collection.json, §3 input): which mesh and label files make the
// collection, label renames and merges, per-mesh weights w_m (§5.2), transforms and painted vertex
// weights (§7.3: a weight file or region rules), the slot list and optional slots. Parsed from text
// without exceptions; unknown keys are errors. See MANIFEST.md.
#pragma once

#include <nlohmann/json.hpp>

#include <Eigen/Core>
#include <cctype>
#include <cmath>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <string_view>
#include <vector>

#include "icomp/collection/build_collection.hpp"
#include "icomp/collection/vertex_weights.hpp"
#include "icomp/core/error.hpp"

namespace icomp {

struct ManifestMesh {
  std::string mesh;    // path relative to the manifest's folder
  std::string labels;  // label file (PSB "_labels.txt" or ".seg"); empty: a sibling file or the mesh's own groups
  double weight = 1.0;
  std::optional<Eigen::Matrix4d> transform;
  std::string vertex_weights;  // §7.3 weight file, one number per vertex; empty: none
  std::map<std::string, double> region_weights;  // §7.3 "label -> weight" rules for this mesh
};

struct Manifest {
  std::vector<ManifestMesh> meshes;
  std::string reference;   // mesh file the others align to (empty: automatic)
  CollectionOptions options;  // name, renames, merges, slots, optional, align, sizes, top-level
                              // region_weights (weights, transforms and vertex weights are per
                              // mesh above; load_collection fills them in)
};

namespace manifest_detail {

inline Error bad(const std::string& file, const std::string& what) {
  return make_error(ErrorCode::Parse, file + ": " + what);
}

inline Status only_keys(const nlohmann::json& obj, const std::set<std::string>& allowed, const std::string& file,
                        const std::string& where) {
  for (auto it = obj.begin(); it != obj.end(); ++it)
    if (!allowed.count(it.key())) {
      std::string list;
      for (const auto& a : allowed) list += (list.empty() ? "" : ", ") + a;
      return bad(file, "unknown key \"" + it.key() + "\" in " + where + " (allowed: " + list + ")");
    }
  return {};
}

inline Status string_map(const nlohmann::json& j, const std::string& file, const std::string& key,
                         std::map<std::string, std::string>& out) {
  if (!j.is_object()) return bad(file, "\"" + key + "\" must be an object {\"from\": \"to\"}");
  for (auto it = j.begin(); it != j.end(); ++it) {
    if (!it.value().is_string()) return bad(file, "\"" + key + "\": the value for \"" + it.key() + "\" must be a string");
    out[it.key()] = it.value().get<std::string>();
  }
  return {};
}

inline Status string_list(const nlohmann::json& j, const std::string& file, const std::string& key,
                          std::vector<std::string>& out) {
  if (!j.is_array()) return bad(file, "\"" + key + "\" must be an array of strings");
  for (const auto& v : j) {
    if (!v.is_string()) return bad(file, "\"" + key + "\" must be an array of strings");
    out.push_back(v.get<std::string>());
  }
  return {};
}

// {"label": w} with every w finite and >= 0.
inline Status weight_map(const nlohmann::json& j, const std::string& file, const std::string& where,
                         std::map<std::string, double>& out) {
  if (!j.is_object()) return bad(file, where + ": \"region_weights\" must be an object {\"label\": weight}");
  for (auto it = j.begin(); it != j.end(); ++it) {
    const nlohmann::json& w = it.value();
    if (!w.is_number() || !is_vertex_weight(w.get<double>()))
      return bad(file, where + ": the region weight of \"" + it.key() + "\" must be a finite number >= 0");
    out[it.key()] = w.get<double>();
  }
  return {};
}

// An axis ("+Y", "-z", "X") or a vector [x, y, z], non-zero and finite.
inline Status direction(const nlohmann::json& j, const std::string& file, const std::string& where,
                                Eigen::Vector3d& out) {
  const std::string expected = "\"" + where + "\" must be an axis such as \"+Y\" or \"-Z\", or a vector [x, y, z]";
  if (j.is_string()) {
    std::string a = j.get<std::string>();
    double sign = 1;
    if (!a.empty() && (a[0] == '+' || a[0] == '-')) {
      sign = a[0] == '-' ? -1 : 1;
      a = a.substr(1);
    }
    if (a.size() != 1) return bad(file, expected);
    const char axis = static_cast<char>(std::toupper(static_cast<unsigned char>(a[0])));
    if (axis < 'X' || axis > 'Z') return bad(file, expected);
    out = Eigen::Vector3d::Zero();
    out(axis - 'X') = sign;
    return {};
  }
  if (!j.is_array() || j.size() != 3) return bad(file, expected);
  for (int i = 0; i < 3; ++i) {
    if (!j[i].is_number() || !std::isfinite(j[i].get<double>())) return bad(file, expected);
    out(i) = j[i].get<double>();
  }
  if (!(out.norm() > 1e-12)) return bad(file, "\"" + where + "\" must not be the zero vector");
  if (!std::isfinite(out.squaredNorm())) return bad(file, "\"" + where + "\" is too long a vector (its length overflows)");
  return {};
}

inline Expected<Eigen::Matrix4d> matrix4(const nlohmann::json& j, const std::string& file, const std::string& where) {
  // 16 numbers row-major, or 4 rows of 4.
  std::vector<double> v;
  if (j.is_array() && j.size() == 4 && j[0].is_array()) {
    for (const auto& row : j) {
      if (!row.is_array() || row.size() != 4) return bad(file, where + ": \"transform\" rows must have 4 numbers");
      for (const auto& x : row) {
        if (!x.is_number()) return bad(file, where + ": \"transform\" must hold numbers");
        v.push_back(x.get<double>());
      }
    }
  } else if (j.is_array() && j.size() == 16) {
    for (const auto& x : j) {
      if (!x.is_number()) return bad(file, where + ": \"transform\" must hold numbers");
      v.push_back(x.get<double>());
    }
  } else {
    return bad(file, where + ": \"transform\" must be 16 numbers (row-major) or 4 rows of 4");
  }
  Eigen::Matrix4d T;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) T(r, c) = v[4 * r + c];
  if (T(3, 0) != 0 || T(3, 1) != 0 || T(3, 2) != 0 || T(3, 3) != 1)
    return bad(file, where + ": \"transform\" must be affine (last row 0 0 0 1)");
  return T;
}

}  // namespace manifest_detail

// Parses collection.json text; `file` names it in every error.
inline Expected<Manifest> parse_manifest(std::string_view text, const std::string& file) {
  using namespace manifest_detail;
  const nlohmann::json j = nlohmann::json::parse(text.begin(), text.end(), nullptr, false);
  if (j.is_discarded()) return bad(file, "not valid JSON");
  if (!j.is_object()) return bad(file, "the manifest must be a JSON object");
  ICOMP_TRY(only_keys(j, {"name", "meshes", "rename", "merge", "slots", "optional", "missing", "options", "version",
                          "region_weights", "up", "front"},
                      file, "the manifest"));
  Manifest m;
  if (j.contains("version") && !(j["version"].is_number_integer() && j["version"].get<int>() == 1))
    return bad(file, "\"version\" must be 1");
  if (j.contains("name")) {
    if (!j["name"].is_string()) return bad(file, "\"name\" must be a string");
    m.options.name = j["name"].get<std::string>();
  }
  if (!j.contains("meshes") || !j["meshes"].is_array() || j["meshes"].empty())
    return bad(file, "\"meshes\" must be a non-empty array of mesh entries");
  for (size_t i = 0; i < j["meshes"].size(); ++i) {
    const nlohmann::json& e = j["meshes"][i];
    const std::string where = "meshes[" + std::to_string(i) + "]";
    ManifestMesh mm;
    if (e.is_string()) {
      mm.mesh = e.get<std::string>();
    } else if (e.is_object()) {
      ICOMP_TRY(only_keys(e, {"mesh", "labels", "weight", "transform", "vertex_weights", "region_weights"}, file, where));
      if (!e.contains("mesh") || !e["mesh"].is_string()) return bad(file, where + ": \"mesh\" (a file name) is required");
      mm.mesh = e["mesh"].get<std::string>();
      if (e.contains("labels")) {
        if (!e["labels"].is_string()) return bad(file, where + ": \"labels\" must be a file name");
        mm.labels = e["labels"].get<std::string>();
      }
      if (e.contains("weight")) {
        if (!e["weight"].is_number()) return bad(file, where + ": \"weight\" must be a number in [0, 1]");
        mm.weight = e["weight"].get<double>();
        if (!(mm.weight >= 0 && mm.weight <= 1)) return bad(file, where + ": \"weight\" must be in [0, 1]");
      }
      if (e.contains("transform")) {
        ICOMP_TRY_ASSIGN(mm.transform, matrix4(e["transform"], file, where));
      }
      if (e.contains("vertex_weights") && e.contains("region_weights"))
        return bad(file, where + " (" + mm.mesh + "): give either \"vertex_weights\" (a weight file) or \"region_weights\" "
                                 "(rules), not both");
      if (e.contains("vertex_weights")) {
        if (!e["vertex_weights"].is_string() || e["vertex_weights"].get<std::string>().empty())
          return bad(file, where + ": \"vertex_weights\" must be a file name");
        mm.vertex_weights = e["vertex_weights"].get<std::string>();
      }
      if (e.contains("region_weights"))
        ICOMP_TRY(weight_map(e["region_weights"], file, where + " (" + mm.mesh + ")", mm.region_weights));
    } else {
      return bad(file, where + " must be a file name or an object {\"mesh\": ...}");
    }
    if (mm.mesh.empty()) return bad(file, where + ": empty mesh file name");
    m.meshes.push_back(std::move(mm));
  }
  if (j.contains("region_weights")) ICOMP_TRY(weight_map(j["region_weights"], file, "the manifest", m.options.region_weights));
  if (j.contains("rename")) ICOMP_TRY(string_map(j["rename"], file, "rename", m.options.label_renames));
  if (j.contains("merge")) ICOMP_TRY(string_map(j["merge"], file, "merge", m.options.label_merges));
  if (j.contains("optional")) ICOMP_TRY(string_list(j["optional"], file, "optional", m.options.optional_slots));
  if (j.contains("missing")) {
    std::map<std::string, std::string> policies;
    ICOMP_TRY(string_map(j["missing"], file, "missing", policies));
    for (const auto& [label, policy] : policies) {
      bool known = false;
      for (MissingLabel p : {MissingLabel::Merge, MissingLabel::Optional, MissingLabel::LeaveOut})
        if (policy == to_string(p)) { m.options.missing_labels[label] = p; known = true; }
      if (!known)
        return bad(file, "missing." + label + " is \"" + shown_name(policy, 40) + "\"; it must be \"merge\", \"optional\" or \"leave_out\"");
    }
  }
  if (j.contains("slots")) {
    if (!j["slots"].is_array()) return bad(file, "\"slots\" must be an array");
    for (size_t i = 0; i < j["slots"].size(); ++i) {
      const nlohmann::json& s = j["slots"][i];
      const std::string where = "slots[" + std::to_string(i) + "]";
      if (s.is_string()) {
        m.options.slots.push_back(s.get<std::string>());
      } else if (s.is_object()) {
        ICOMP_TRY(only_keys(s, {"name", "optional"}, file, where));
        if (!s.contains("name") || !s["name"].is_string()) return bad(file, where + ": \"name\" is required");
        m.options.slots.push_back(s["name"].get<std::string>());
        if (s.contains("optional")) {
          if (!s["optional"].is_boolean()) return bad(file, where + ": \"optional\" must be true or false");
          if (s["optional"].get<bool>()) m.options.optional_slots.push_back(s["name"].get<std::string>());
        }
      } else {
        return bad(file, where + " must be a slot name or {\"name\": ..., \"optional\": true}");
      }
    }
  }
  for (const char* key : {"up", "front"})
    if (j.contains(key)) {
      Eigen::Vector3d d;
      ICOMP_TRY(direction(j[key], file, key, d));
      (std::string(key) == "up" ? m.options.frame.up : m.options.frame.front) = d;
    }
  if (m.options.frame.up && m.options.frame.front &&
      std::abs(m.options.frame.up->normalized().dot(m.options.frame.front->normalized())) > 0.99)
    return bad(file, "\"up\" and \"front\" must not be parallel");
  if (j.contains("options")) {
    const nlohmann::json& o = j["options"];
    if (!o.is_object()) return bad(file, "\"options\" must be an object");
    ICOMP_TRY(only_keys(o, {"align", "reference", "common_size", "tiny_patch_faces", "merge_missing_labels", "keep_matched_instances"},
                        file, "options"));
    if (o.contains("align")) {
      if (!o["align"].is_boolean()) return bad(file, "options.align must be true or false");
      m.options.align = o["align"].get<bool>();
    }
    if (o.contains("reference")) {
      if (!o["reference"].is_string()) return bad(file, "options.reference must be a mesh file name");
      m.reference = o["reference"].get<std::string>();
    }
    if (o.contains("common_size")) {
      if (!o["common_size"].is_number() || !(o["common_size"].get<double>() >= kMinCommonSize) ||
          !(o["common_size"].get<double>() <= kMaxCommonSize))
        return bad(file, "options.common_size must be a number from 1e-06 to 1e+06");
      m.options.common_size = o["common_size"].get<double>();
    }
    if (o.contains("tiny_patch_faces")) {
      if (!o["tiny_patch_faces"].is_number_integer() || o["tiny_patch_faces"].get<int64_t>() < 0 ||
          o["tiny_patch_faces"].get<int64_t>() > 1000000)
        return bad(file, "options.tiny_patch_faces must be an integer from 0 to 1000000");
      m.options.tiny_patch_faces = o["tiny_patch_faces"].get<int>();
    }
    if (o.contains("merge_missing_labels")) {
      if (!o["merge_missing_labels"].is_boolean()) return bad(file, "options.merge_missing_labels must be true or false");
      m.options.merge_missing_labels = o["merge_missing_labels"].get<bool>();
    }
    if (o.contains("keep_matched_instances")) {
      if (!o["keep_matched_instances"].is_boolean()) return bad(file, "options.keep_matched_instances must be true or false");
      m.options.keep_matched_instances = o["keep_matched_instances"].get<bool>();
    }
  }
  return m;
}

// The manifest as JSON text (what `icomp example` writes).
inline std::string manifest_json(const Manifest& m) {
  nlohmann::json j = nlohmann::json::object();
  j["version"] = 1;
  j["name"] = m.options.name;
  nlohmann::json meshes = nlohmann::json::array();
  for (const auto& e : m.meshes) {
    nlohmann::json me = {{"mesh", e.mesh}};
    if (!e.labels.empty()) me["labels"] = e.labels;
    if (e.weight != 1.0) me["weight"] = e.weight;
    if (e.transform) {
      nlohmann::json t = nlohmann::json::array();
      for (int r = 0; r < 4; ++r) t.push_back({(*e.transform)(r, 0), (*e.transform)(r, 1), (*e.transform)(r, 2), (*e.transform)(r, 3)});
      me["transform"] = t;
    }
    if (!e.vertex_weights.empty()) me["vertex_weights"] = e.vertex_weights;
    if (!e.region_weights.empty()) me["region_weights"] = e.region_weights;
    meshes.push_back(me);
  }
  j["meshes"] = meshes;
  if (!m.options.label_renames.empty()) j["rename"] = m.options.label_renames;
  if (!m.options.label_merges.empty()) j["merge"] = m.options.label_merges;
  if (!m.options.slots.empty()) j["slots"] = m.options.slots;
  if (!m.options.optional_slots.empty()) j["optional"] = m.options.optional_slots;
  for (const auto& [label, policy] : m.options.missing_labels) j["missing"][label] = to_string(policy);
  if (!m.options.region_weights.empty()) j["region_weights"] = m.options.region_weights;
  if (m.options.frame.up) j["up"] = {m.options.frame.up->x(), m.options.frame.up->y(), m.options.frame.up->z()};
  if (m.options.frame.front)
    j["front"] = {m.options.frame.front->x(), m.options.frame.front->y(), m.options.frame.front->z()};
  return j.dump(2, ' ', false, nlohmann::json::error_handler_t::replace) + "\n";
}

}  // namespace icomp
