// What `icomp inspect` shows about a Collection (§3): meshes (with where their §7.3 vertex weights
// come from), slots, borders with per-mesh loop length and vertex count, the slot graph and every
// problem, as text or as one JSON object with keys meshes, slots, borders, graph, problems, buildable.
#pragma once

#include <nlohmann/json.hpp>

#include <cstdio>
#include <string>
#include <vector>

#include "icomp/collection/collection.hpp"
#include "icomp/collection/kit_prediction.hpp"

namespace icomp {

// Length of a closed vertex loop.
inline double loop_length(const Eigen::MatrixXd& V, const std::vector<int>& loop) {
  double len = 0;
  for (size_t i = 0; i < loop.size(); ++i) len += (V.row(loop[i]) - V.row(loop[(i + 1) % loop.size()])).norm();
  return len;
}

// A mesh's painted §7.3 weights: their source and range (all 1 without any).
struct VertexWeightSummary {
  VertexWeightSource source = VertexWeightSource::None;
  double min = 1, max = 1;
};

inline VertexWeightSummary vertex_weight_summary(const Collection& c, size_t m) {
  VertexWeightSummary s;
  s.source = c.info[m].vertex_weights;
  if (m < c.vertex_weights.size() && c.vertex_weights[m].size() > 0) {
    s.min = c.vertex_weights[m].minCoeff();
    s.max = c.vertex_weights[m].maxCoeff();
  }
  return s;
}

inline nlohmann::json collection_report_json(const Collection& c) {
  using nlohmann::json;
  json meshes = json::array();
  for (size_t m = 0; m < c.meshes.size(); ++m) {
    const MeshInfo& info = c.info[m];
    const VertexWeightSummary w = vertex_weight_summary(c, m);
    meshes.push_back({{"name", c.meshes[m].name}, {"source", info.source}, {"vertices", c.meshes[m].num_vertices()},
                      {"faces", c.meshes[m].num_faces()}, {"closed_manifold", info.closed_manifold},
                      {"genus", info.genus}, {"self_crossings", info.self_crossings}, {"residual", info.residual}, {"reference", info.reference},
                      {"transform_given", info.transform_given}, {"weight", c.weights[m]},
                      {"vertex_weights", {{"source", to_string(w.source)}, {"min", w.min}, {"max", w.max}}}});
  }
  json slots = json::array();
  for (const auto& s : c.slots) {
    json present = json::array();
    for (int m : s.meshes) present.push_back(c.meshes[m].name);
    slots.push_back({{"name", s.name}, {"label", s.label}, {"instance", s.instance}, {"optional", s.optional},
                     {"meshes", present}});
  }
  json borders = json::array();
  for (const auto& b : c.borders) {
    json per = json::array();
    for (size_t m = 0; m < c.meshes.size(); ++m) {
      if (b.loops[m].empty()) continue;
      per.push_back({{"mesh", c.meshes[m].name}, {"loop_vertices", b.loops[m].size()},
                     {"loop_length", loop_length(c.meshes[m].V, b.loops[m])}});
    }
    borders.push_back({{"name", b.name}, {"slot_a", c.slots[b.slot_a].name}, {"slot_b", c.slots[b.slot_b].name},
                       {"meshes", per}});
  }
  json cycles = json::array();
  for (const auto& cycle : c.graph.cycles) {
    json names = json::array();
    for (int s : cycle) names.push_back(c.slots[s].name);
    cycles.push_back(names);
  }
  json problems = json::array();
  for (const auto& p : c.problems) {
    json jp = {{"kind", p.kind}, {"severity", to_string(p.severity)}, {"message", p.message}};
    if (!p.mesh.empty()) jp["mesh"] = p.mesh;
    if (!p.border.empty()) jp["border"] = p.border;
    if (p.vertex >= 0) jp["vertex"] = p.vertex;
    problems.push_back(jp);
  }
  const KitPrediction predicted = predict_kit(c);
  json per_mesh = json::array();
  for (size_t m = 0; m < c.meshes.size(); ++m) {
    json gives = json::array(), loses = json::array();
    for (const KitSlot& s : predicted.kit.slots)
      (predicted.kit.component_index(c.mesh_id(static_cast<int>(m)), s.name) >= 0 ? gives : loses).push_back(s.name);
    per_mesh.push_back({{"mesh", c.meshes[m].name}, {"gives", gives}, {"loses", loses}});
  }
  json left_out = predicted.left_out;
  return {{"name", c.name},
          {"buildable", c.buildable()},
          {"prediction", {{"components", predicted.kit.components.size()}, {"possible", predicted.possible},
                          {"combinations", static_cast<double>(predicted.combinations)}, {"meshes", per_mesh},
                          {"left_out", left_out}}},
          {"meshes", meshes},
          {"slots", slots},
          {"borders", borders},
          {"graph", {{"is_tree", c.graph.is_tree()}, {"components", c.graph.components}, {"cycles", cycles}}},
          {"problems", problems}};
}

inline std::string collection_report_text(const Collection& c) {
  std::string out;
  char line[512];
  std::snprintf(line, sizeof line, "collection %s: %zu meshes, %zu slots, %zu borders\n\nmeshes\n", c.name.c_str(),
                c.meshes.size(), c.slots.size(), c.borders.size());
  out += line;
  for (size_t m = 0; m < c.meshes.size(); ++m) {
    const MeshInfo& info = c.info[m];
    std::snprintf(line, sizeof line, "  %-24s %7d vertices %7d faces  genus %s  residual %.4f%s%s",
                  c.meshes[m].name.c_str(), c.meshes[m].num_vertices(), c.meshes[m].num_faces(),
                  info.genus >= 0 ? std::to_string(info.genus).c_str() : "-", info.residual,
                  info.reference ? "  (reference)" : "", info.transform_given ? "  (transform given)" : "");
    out += line;
    const VertexWeightSummary w = vertex_weight_summary(c, m);
    if (w.source != VertexWeightSource::None) {
      std::snprintf(line, sizeof line, "  vertex weights (%s) %g to %g", to_string(w.source), w.min, w.max);
      out += line;
    }
    out += "\n";
  }
  out += "\nslots\n";
  for (const auto& s : c.slots) {
    std::snprintf(line, sizeof line, "  %-24s label %-12s in %zu of %zu meshes%s\n", s.name.c_str(), s.label.c_str(),
                  s.meshes.size(), c.meshes.size(), s.optional ? "  (optional)" : "");
    out += line;
  }
  out += "\nborders (per mesh: loop vertices / loop length)\n";
  for (const auto& b : c.borders) {
    std::snprintf(line, sizeof line, "  %s: %d loops\n", b.name.c_str(), b.num_loops());
    out += line;
    std::string row = "   ";
    for (size_t m = 0; m < c.meshes.size(); ++m) {
      if (b.loops[m].empty()) std::snprintf(line, sizeof line, " %s -", c.meshes[m].name.c_str());
      else std::snprintf(line, sizeof line, " %s %zu/%.3f", c.meshes[m].name.c_str(), b.loops[m].size(),
                         loop_length(c.meshes[m].V, b.loops[m]));
      if (row.size() + std::string(line).size() > 100) { out += row + "\n"; row = "   "; }
      row += line;
    }
    out += row + "\n";
  }
  out += "\nslot graph: ";
  if (c.graph.is_tree()) out += "a tree\n";
  else {
    out += std::to_string(c.graph.components) + " component(s), " + std::to_string(c.graph.cycles.size()) + " cycle(s)\n";
    for (const auto& cycle : c.graph.cycles) {
      std::string names;
      for (int s : cycle) names += (names.empty() ? "" : " - ") + c.slots[s].name;
      out += "  cycle: " + names + "\n";
    }
  }
  const KitPrediction predicted = predict_kit(c);
  std::snprintf(line, sizeof line, "\nkit (before any stage runs): %zu components of %d possible (coverage %.1f%%), %.0f combinations\n",
                predicted.kit.components.size(), predicted.possible,
                predicted.possible > 0 ? 100.0 * static_cast<double>(predicted.kit.components.size()) / predicted.possible : 0.0,
                static_cast<double>(predicted.combinations));
  out += line;
  for (size_t m = 0; m < c.meshes.size(); ++m) {
    std::string loses;
    int gives = 0;
    for (const KitSlot& s : predicted.kit.slots) {
      if (predicted.kit.component_index(c.mesh_id(static_cast<int>(m)), s.name) >= 0) ++gives;
      else loses += (loses.empty() ? "" : ", ") + s.name;
    }
    std::snprintf(line, sizeof line, "  %-24s gives %d of %zu slots%s", c.meshes[m].name.c_str(), gives,
                  predicted.kit.slots.size(), loses.empty() ? "" : "; not ");
    out += line + loses + "\n";
  }
  out += "\nproblems\n";
  if (c.problems.empty()) out += "  none\n";
  for (const auto& p : c.problems) out += std::string("  ") + to_string(p.severity) + ": " + p.message + "\n";
  out += c.buildable() ? "\nthe collection can be built\n" : "\nthe collection cannot be built\n";
  return out;
}

}  // namespace icomp
