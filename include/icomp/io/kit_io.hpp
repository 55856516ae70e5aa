// A built kit as files (the §6 hand-off): kit.json, report.json, per component STL, GLB and 3MF,
// and per mesh a distortion heat-map GLB (Fig. 23). The same bytes serve the CLI (written to a
// folder) and the wasm module (returned to the page); reading a kit back loads component geometry.
#pragma once

#include <nlohmann/json.hpp>

#include <algorithm>
#include <map>
#include <string>
#include <vector>

#include "icomp/assembly/kit.hpp"
#include "icomp/components/printed_pin.hpp"
#include "icomp/core/error.hpp"
#include "icomp/io/file.hpp"
#include "icomp/io/file_set.hpp"
#include "icomp/io/gltf.hpp"
#include "icomp/io/mesh_io.hpp"
#include "icomp/io/safe_file_name.hpp"
#include "icomp/io/stl.hpp"
#include "icomp/io/threemf.hpp"
#include "icomp/pipeline.hpp"

namespace icomp {

// report.json: what every stage measured. Timings make it differ between runs; the kit itself
// (kit.json and the component files) is byte-identical for the same input and options.
// A warning as report.json has it: kind, severity and message, and what it concerns where known.
inline nlohmann::json problem_json(const Problem& p) {
  nlohmann::json j = {{"kind", p.kind}, {"severity", to_string(p.severity)}, {"message", p.message}};
  if (!p.mesh.empty()) j["mesh"] = p.mesh;
  if (!p.slot.empty()) j["slot"] = p.slot;
  if (!p.border.empty()) j["border"] = p.border;
  if (p.vertex >= 0) j["vertex"] = p.vertex;
  return j;
}

inline nlohmann::json problems_json(const std::vector<Problem>& problems) {
  nlohmann::json out = nlohmann::json::array();
  for (const Problem& p : problems) out.push_back(problem_json(p));
  return out;
}

// A height (mm) as JSON: null for +∞ (does not fit at any height tried).
inline nlohmann::json height_json(double mm) { return std::isfinite(mm) ? nlohmann::json(mm) : nlohmann::json(nullptr); }

inline nlohmann::json print_heights_json(const std::map<std::string, double>& heights) {
  nlohmann::json out = nlohmann::json::object();
  for (const auto& [kind, mm] : heights) out[kind] = height_json(mm);
  return out;
}

inline nlohmann::json build_report_json(const KitBuild& build, double peak_memory_mb = -1) {
  using nlohmann::json;
  const BuildReport& r = build.report;
  json meshes = json::array(), borders = json::array(), components = json::array(), stages = json::array();
  for (const MeshReport& m : r.meshes)
    meshes.push_back({{"name", m.name}, {"vertices", m.vertices}, {"faces", m.faces}, {"arap_energy", m.arap_energy},
                      {"max_displacement_rel", m.max_displacement_rel}, {"mean_displacement_rel", m.mean_displacement_rel},
                      {"self_crossings", m.self_crossings}, {"input_self_crossings", m.input_self_crossings},
                      {"fold_pose_weight", m.fold_pose_weight},
                      {"fold_guarded_slots", m.fold_guarded_slots}, {"c1_blend", m.c1_blend},
                      {"c1_blended_slots", m.c1_blended_slots}, {"relaxed_vertices", m.relaxed_vertices},
                      {"relax_max_move_rel", m.relax_max_move_rel}});
  for (const BorderReport& b : r.borders)
    borders.push_back({{"name", b.name}, {"meshes", b.meshes}, {"E_dis_initial", b.E_dis_initial},
                       {"E_dis_final", b.E_dis_final}, {"contour_iterations", b.contour_iterations},
                       {"contour_objective", b.contour_objective}, {"contour_pairs", b.contour_pairs},
                       {"common_loop_vertices", b.common_loop_vertices}, {"loop_vertices_inserted", b.loop_vertices_inserted},
                       {"max_loop_mismatch_rel", b.max_loop_mismatch_rel},
                       {"seam_normal_angle_deg_before", b.seam_normal_angle_deg_before},
                       {"seam_normal_angle_deg_after", b.seam_normal_angle_deg_after}, {"has_connector", b.has_connector},
                       {"connector_kind", b.connector_kind}, {"connector_size_mm", b.connector_size_mm},
                       {"connector_depth_mm", b.connector_depth_mm},
                       {"connector_misses", b.connector_misses}, {"fits_from_print_height_mm", print_heights_json(b.fits_from_print_height_mm)}, {"cap_crossings", b.cap_crossings},
                       {"cap_crossing_from_rim_mm", b.cap_crossing_from_rim_mm}, {"folded_components", b.folded_components},
                       {"unfolded_vertices", b.unfolded_vertices}, {"unfold_max_move_mm", b.unfold_max_move_mm},
                       {"warnings", problems_json(b.warnings)}});
  for (const ComponentReport& c : r.components) {
    const int k = build.kit.component_index(c.mesh, c.slot);
    const std::string file = k >= 0 && build.kit.components[k].files.count("stl") ? build.kit.components[k].files.at("stl") : "";
    components.push_back({{"id", c.id}, {"file", file}, {"mesh", c.mesh}, {"slot", c.slot}, {"watertight", c.watertight},
                          {"genus", c.genus}, {"volume_mm3", c.volume_mm3}, {"self_crossings", c.self_crossings}});
  }
  for (const StageReport& s : r.stages) stages.push_back({{"name", s.name}, {"seconds", s.seconds}});
  json cycles = json::array();
  for (const CycleReport& c : r.cycles)
    cycles.push_back({{"cycles", c.cycles}, {"borders", c.borders}});
  json out = {{"meshes", meshes}, {"borders", borders}, {"components", components}, {"stages", stages},
              {"total_seconds", r.total_seconds}, {"mm_per_unit", r.mm_per_unit},
              {"total_arap_energy", r.total_arap_energy}, {"cycles", cycles}, {"fold_guard_crossings", r.fold_guard_crossings},
              {"fold_guard_kept", r.fold_guard_kept}, {"fold_guard_c1_crossings", r.fold_guard_c1_crossings},
              {"warnings", problems_json(r.warnings)}, {"collection", problems_json(r.collection)},
              {"combinations", combination_count(build.kit)},
              {"coverage", {{"components", r.components.size()}, {"possible", r.coverage_possible}, {"ratio", r.coverage()}}}};
  const KitPrintHeights heights = kit_print_heights(r.borders);
  out["print_height_mm"] = r.print_height_mm;
  out["stability"] = {{"samples", r.stability_samples}, {"standing", r.stability_standing},
                      {"share", r.stability_samples ? double(r.stability_standing) / r.stability_samples : 0.0}};
  if (r.sibling.measured) {
    const BuildReport::Sibling& s = r.sibling;
    out["sibling_interference"] = {{"pairs", s.pairs}, {"triples", s.triples}, {"measured", s.boxes_overlapping},
                                   {"interfering", s.interfering}, {"exact", s.exact}, {"combinations", s.combinations},
                                   {"free", s.clear}, {"seconds", s.seconds}, {"interfering_triples", s.interfering_triples},
                                   {"samples", s.samples}, {"share_standard_error", s.standard_error},
                                   {"share", (s.exact || s.samples > 0) && s.combinations > 0 ? json(1.0 - s.clear / s.combinations) : json(nullptr)}};
  }
  out["connector_print_heights_mm"] = {{"every_border_keyed", height_json(heights.keyed_mm)},
                                       {"every_border_connected", height_json(heights.any_mm)}};
  if (peak_memory_mb >= 0) out["peak_memory_mb"] = peak_memory_mb;
  return out;
}

namespace kit_io_detail {

// Per component its file stem "components/<mesh>_<slot>", per mesh "heatmaps/<mesh>": names
// from the safe character set, unique within the kit (a clash gets "-2", "-3", … and a warning).
struct KitFileStems {
  std::vector<std::string> components, heatmaps;
  std::vector<std::string> pins;  // per border ("" where its connector is not a pin)
  std::vector<Problem> warnings;
};

inline KitFileStems kit_file_stems(const Kit& kit) {
  KitFileStems out;
  std::vector<std::string> wanted;
  for (const KitComponent& c : kit.components) wanted.push_back("components/" + safe_file_name(c.mesh) + "_" + safe_file_name(c.slot));
  std::vector<std::string> renamed;
  out.components = unique_file_names(wanted, &renamed);
  wanted.clear();
  for (const std::string& m : kit.meshes) wanted.push_back("heatmaps/" + safe_file_name(m));
  out.heatmaps = unique_file_names(wanted, &renamed);
  wanted.clear();
  std::vector<size_t> pin_border;
  for (size_t b = 0; b < kit.borders.size(); ++b)
    if (kit.borders[b].connector.kind == "pin") {
      wanted.push_back("pins/" + safe_file_name(kit.borders[b].name));
      pin_border.push_back(b);
    }
  const std::vector<std::string> pins = unique_file_names(wanted, &renamed);
  out.pins.assign(kit.borders.size(), "");
  for (size_t i = 0; i < pins.size(); ++i) out.pins[pin_border[i]] = pins[i];
  for (const std::string& r : renamed)
    out.warnings.push_back(build_warning("file_renamed", "two kit files would have one name; renamed " + r + " (file names keep A-Z a-z 0-9 . _ -)"));
  return out;
}

// Blue (no distortion) → white → red (the collection's 95th-percentile distortion and above).
inline Eigen::MatrixXd heat_colors(const Eigen::VectorXd& value, double high) {
  Eigen::MatrixXd C(value.size(), 3);
  for (Eigen::Index i = 0; i < value.size(); ++i) {
    const double t = high > 0 ? std::min(1.0, value(i) / high) : 0.0;
    if (t < 0.5) C.row(i) << 2 * t, 2 * t, 1.0;
    else C.row(i) << 1.0, 2 - 2 * t, 2 - 2 * t;
  }
  return C;
}

// A kit names its component files; a name leaving the kit folder ("../", "/etc/…") is refused
// before anything is read, and the message does not echo a long name whole.
inline Status check_component_path(const KitComponent& c, const std::string& path, const std::string& where) {
  if (is_contained_relative_path(path)) return {};
  const std::string shown = path.size() > 80 ? path.substr(0, 80) + "…" : path;
  return make_error(ErrorCode::Io, where + "/kit.json: component \"" + c.id + "\" names the file \"" + shown +
                                       "\", which is not a path inside the kit folder");
}

}  // namespace kit_io_detail

// heatmaps/<mesh>.glb: every deformed mesh (millimetres) coloured by its per-vertex ARAP
// distortion, on one scale for the whole collection so meshes can be compared (Fig. 23).
inline Expected<FileSet> heatmap_files(const KitBuild& build, const kit_io_detail::KitFileStems& stems) {
  using namespace kit_io_detail;
  std::vector<double> all;
  for (const Eigen::VectorXd& d : build.distortion) all.insert(all.end(), d.data(), d.data() + d.size());
  double high = 0;
  if (!all.empty()) {
    std::nth_element(all.begin(), all.begin() + all.size() * 95 / 100, all.end());
    high = all[all.size() * 95 / 100];
  }
  FileSet files;
  for (size_t m = 0; m < build.deformed.size() && m < build.distortion.size() && m < stems.heatmaps.size(); ++m) {
    GlbWriteOptions colors;
    colors.vertex_colors = heat_colors(build.distortion[m], high);
    Mesh heat = build.deformed[m];
    heat.V *= build.report.mm_per_unit;
    ICOMP_TRY_ASSIGN(std::string glb, write_glb_bytes(heat, colors));
    files.push_back({stems.heatmaps[m] + ".glb", std::move(glb)});
  }
  return files;
}

inline Expected<FileSet> heatmap_files(const KitBuild& build) {
  return heatmap_files(build, kit_io_detail::kit_file_stems(build.kit));
}

// Every file of the kit folder. Sets each component's `files` entries in `build.kit` first, and
// adds a warning to the report for each file name that had to be changed to stay unique.
inline Expected<FileSet> kit_files(KitBuild& build, double peak_memory_mb = -1) {
  using namespace kit_io_detail;
  const KitFileStems stems = kit_file_stems(build.kit);
  for (const Problem& w : stems.warnings) build.report.warnings.push_back(w);
  FileSet files;
  for (size_t k = 0; k < build.kit.components.size(); ++k) {
    KitComponent& c = build.kit.components[k];
    const std::string& stem = stems.components[k];
    c.files = {{"stl", stem + ".stl"}, {"glb", stem + ".glb"}, {"3mf", stem + ".3mf"}};
    files.push_back({c.files["stl"], write_stl_binary(c.geometry)});
    GlbWriteOptions glb_options;
    glb_options.smooth_groups = c.face_border;  // a cap meets its part at a crease, however shallow
    ICOMP_TRY_ASSIGN(std::string glb, write_glb_bytes(c.geometry, glb_options));
    files.push_back({c.files["glb"], std::move(glb)});
    ICOMP_TRY_ASSIGN(std::string threemf, threemf_bytes(c.geometry));
    files.push_back({c.files["3mf"], std::move(threemf)});
  }
  // A pin per pin border to print instead of cutting filament: its diameter and length.
  for (size_t b = 0; b < build.kit.borders.size(); ++b) {
    KitConnector& pin = build.kit.borders[b].connector;
    if (stems.pins[b].empty()) continue;
    Expected<Mesh> made = printed_pin(pin.size_mm, pin.length_mm);
    if (!made) return made.error().with_context("border " + build.kit.borders[b].name);
    Mesh part = std::move(*made);
    part.name = build.kit.borders[b].name + " pin";
    pin.printed_pin = {{"stl", stems.pins[b] + ".stl"}, {"glb", stems.pins[b] + ".glb"}, {"3mf", stems.pins[b] + ".3mf"}};
    files.push_back({pin.printed_pin["stl"], write_stl_binary(part)});
    ICOMP_TRY_ASSIGN(std::string glb, write_glb_bytes(part));
    files.push_back({pin.printed_pin["glb"], std::move(glb)});
    ICOMP_TRY_ASSIGN(std::string threemf, threemf_bytes(part));
    files.push_back({pin.printed_pin["3mf"], std::move(threemf)});
  }
  ICOMP_TRY_ASSIGN(FileSet heatmaps, heatmap_files(build, stems));
  for (FileEntry& f : heatmaps) files.push_back(std::move(f));
  files.push_back({"kit.json", kit_manifest_json(build.kit).dump(1) + "\n"});
  files.push_back({"report.json", build_report_json(build, peak_memory_mb).dump(1) + "\n"});
  return files;
}

// A kit from its files (kit.json plus the component STL or GLB files it names), e.g. a folder the
// CLI wrote or files the page uploaded. `where` names the kit in errors.
inline Expected<Kit> kit_from_files(const std::map<std::string, std::string>& files, const std::string& where) {
  const auto manifest = files.find("kit.json");
  if (manifest == files.end()) return make_error(ErrorCode::Io, where + ": no kit.json");
  ICOMP_TRY_ASSIGN(Kit kit, parse_kit_manifest(manifest->second, where + "/kit.json"));
  for (KitComponent& c : kit.components) {
    bool loaded = false;
    for (const char* format : {"glb", "stl"}) {
      const auto name = c.files.find(format);
      if (name == c.files.end()) continue;
      ICOMP_TRY(kit_io_detail::check_component_path(c, name->second, where));
      const auto bytes = files.find(name->second);
      if (bytes == files.end()) continue;
      ICOMP_TRY_ASSIGN(c.geometry, read_mesh_bytes(bytes->second, where + "/" + name->second));
      loaded = true;
      break;
    }
    if (!loaded) return make_error(ErrorCode::Io, where + ": component \"" + c.id + "\" has no STL or GLB file in the kit");
  }
  return kit;
}

// Reads kit.json and the component files it names from a folder; a file over `max_bytes` is refused.
inline Expected<Kit> read_kit(const std::string& dir, std::uint64_t max_bytes = kMaxInputFileBytes) {
  ICOMP_TRY_ASSIGN(std::string manifest, read_file(dir + "/kit.json", max_bytes));
  ICOMP_TRY_ASSIGN(Kit listing, parse_kit_manifest(manifest, dir + "/kit.json"));
  std::map<std::string, std::string> files{{"kit.json", manifest}};
  for (const KitComponent& c : listing.components) {
    const auto glb = c.files.find("glb");
    const auto stl = c.files.find("stl");
    const std::string name = glb != c.files.end() ? glb->second : stl != c.files.end() ? stl->second : "";
    if (name.empty()) continue;
    ICOMP_TRY(kit_io_detail::check_component_path(c, name, dir));
    ICOMP_TRY_ASSIGN(files[name], read_file(dir + "/" + name, max_bytes));
  }
  return kit_from_files(files, dir);
}

}  // namespace icomp
