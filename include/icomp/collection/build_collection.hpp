// Builds a Collection (§3) from labelled meshes, purely (no file I/O): label policy (renames,
// merges, tiny patches, labels some meshes lack), alignment from labelled regions, label
// instances, slots, and every mesh's semantic borders as individual edge loops, with every problem.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "icomp/collection/alignment.hpp"
#include "icomp/collection/canonical_frame.hpp"
#include "icomp/collection/collection.hpp"
#include "icomp/collection/label_instances.hpp"
#include "icomp/collection/kit_prediction.hpp"
#include "icomp/collection/label_regions.hpp"
#include "icomp/collection/pinch_repair.hpp"
#include "icomp/collection/semantic_borders.hpp"
#include "icomp/collection/vertex_weights.hpp"
#include "icomp/core/progress.hpp"
#include "icomp/core/topology.hpp"
#include "icomp/io/file.hpp"
#include "icomp/io/label_name.hpp"
#include "icomp/io/safe_file_name.hpp"
#include "icomp/spatial/self_intersection.hpp"

namespace icomp {

inline constexpr double kMinCommonSize = 1e-6, kMaxCommonSize = 1e6;  // CollectionOptions::common_size

struct CollectionOptions {
  std::string name = "collection";
  // Label policy, applied in this order before anything else. A rename gives a label a new name;
  // a merge folds a label into another existing label (both must exist in some mesh).
  std::map<std::string, std::string> label_renames;
  std::map<std::string, std::string> label_merges;
  std::vector<double> weights;  // per mesh w_m ∈ [0,1] (§5.2); empty = all 1
  // Per mesh 4×4 transform to the collection frame; when given it replaces the fit (and the
  // collection keeps the given frame: no canonical rotation, no rescaling).
  std::vector<std::optional<Eigen::Matrix4d>> transforms;
  // Painted §7.3 vertex weights, per mesh either given (#V values, a manifest's weight file; an
  // empty entry gives none) or from "label -> weight" rules on the final labels (after every
  // merge), the mesh's own rules overriding the collection-wide ones label by label. Given values
  // replace the collection-wide rules for their mesh; given values and own rules together are an error.
  std::vector<Eigen::VectorXd> vertex_weights;
  std::map<std::string, double> region_weights;
  std::vector<std::map<std::string, double>> mesh_region_weights;
  std::vector<std::string> slots;           // when non-empty, the exact slot list, in this order
  std::vector<std::string> optional_slots;  // slot or label names some meshes may lack
  bool align = true;                // false: keep the input coordinates
  int reference_mesh = -1;          // -1: chosen automatically (the mesh with the most labels)
  double common_size = 1.0;         // bounding-box diagonal of the reference mesh once aligned (kMinCommonSize to kMaxCommonSize)
  int tiny_patch_faces = 10;        // smaller label patches (not a label's largest) join their neighbour
  // A label some meshes lack (an animal without a tail): merged into the label it shares the
  // longest border with in every mesh, optional (a pick may leave its slots empty), or left out
  // (the meshes without it give none of the slots touching it). Labels not named here are
  // decided by build_collection, by which keeps the more components and combinations.
  std::map<std::string, MissingLabel> missing_labels;
  bool merge_missing_labels = true; // false: a label some meshes lack is an error unless named above or optional
  // A mesh with fewer patches of a label than most (an instance absent, or touching instances
  // painted as one patch): it gives the instances its patches are, a patch covering several joins
  // its only neighbour, and the slots it lacks become optional. false: it is left out of all of
  // that label's slots. Unset: build_collection keeps whichever keeps more (kept_by).
  std::optional<bool> keep_matched_instances;
  AlignmentOptions alignment;
  CanonicalFrameOptions frame;
  InstanceOptions instances;
};

namespace collection_detail {

inline std::string join(const std::vector<std::string>& items, const std::string& sep = ", ") {
  std::string out;
  for (size_t i = 0; i < items.size(); ++i) out += (i ? sep : "") + items[i];
  return out;
}

inline std::string in_quotes(const std::string& s) { return "'" + shown_name(s, 80) + "'"; }

// Per mesh working state while the collection is built.
struct Work {
  bool usable = true;
  Topology topology;
  Eigen::VectorXi labels;  // collection-wide label ids
};

inline void add(Collection& c, const char* kind, Severity s, const std::string& message, const std::string& mesh = {},
                const std::string& border = {}, int vertex = -1) {
  c.problems.push_back({s, message, mesh, border, vertex});
  c.problems.back().kind = kind;
}

inline std::vector<std::string> mesh_names(const Collection& c, const std::vector<int>& ids) {
  std::vector<std::string> out;
  for (int m : ids) out.push_back(c.meshes[m].name);
  return out;
}

inline int label_id_of(const Collection& c, const std::string& label) {
  const auto it = std::find(c.label_names.begin(), c.label_names.end(), label);
  return it == c.label_names.end() ? -1 : static_cast<int>(it - c.label_names.begin());
}

inline bool is_optional(const CollectionOptions& o, const std::string& label, const std::string& slot) {
  for (const auto& s : o.optional_slots)
    if (s == label || s == slot) return true;
  return false;
}

inline Eigen::MatrixXd apply(const Eigen::Matrix4d& T, const Eigen::MatrixXd& V) {
  Eigen::MatrixXd out(V.rows(), 3);
  for (Eigen::Index i = 0; i < V.rows(); ++i)
    out.row(i) = (T.topLeftCorner<3, 3>() * V.row(i).transpose() + T.topRightCorner<3, 1>()).transpose();
  return out;
}

// Coordinates the stages compute with: beyond ±1e30, or spanning less than 1e-30, their squares
// and higher products overflow or vanish in double precision (a crash or a kit of NaN), and a
// mesh whose vertices all lie at one point has nothing to build from. Why V is outside, or "".
inline constexpr double kMaxCoordinate = 1e30, kMinExtent = 1e-30;
inline std::string coordinate_range_problem(const Eigen::MatrixXd& V) {
  if (V.rows() == 0) return "";
  char text[64];
  const double largest = V.cwiseAbs().maxCoeff();
  if (!(largest <= kMaxCoordinate)) {
    std::snprintf(text, sizeof text, "%g", largest);
    return std::string("has coordinates up to ") + text + "; icomp computes with coordinates within ±1e30 (scale the mesh down)";
  }
  const double extent = (V.colwise().maxCoeff() - V.colwise().minCoeff()).maxCoeff();  // no squares: they may vanish
  if (extent == 0) return "has all its vertices at one point";
  if (extent < kMinExtent) {
    std::snprintf(text, sizeof text, "%g", extent);
    return std::string("spans only ") + text + " (its bounding box's longest side); icomp needs at least 1e-30 (scale the mesh up)";
  }
  return "";
}

// Mesh-boundary or non-manifold vertex: where an open border chain may legitimately stop.
inline std::vector<char> rim_vertices(const Topology& t) {
  std::vector<char> rim(t.num_vertices, 0);
  for (int e = 0; e < t.num_edges(); ++e)
    if (t.edge_face_count[e] != 2) rim[t.E(e, 0)] = rim[t.E(e, 1)] = 1;
  return rim;
}

}  // namespace collection_detail

// Stage 1: names, weights, validity, and collection-wide label ids after renames and merges.
inline void collection_labels(Collection& c, std::vector<collection_detail::Work>& work, const CollectionOptions& o) {
  using namespace collection_detail;
  const int nm = static_cast<int>(c.meshes.size());
  if (!(o.common_size >= kMinCommonSize && o.common_size <= kMaxCommonSize)) {
    char text[64];
    std::snprintf(text, sizeof text, "%g", o.common_size);
    add(c, "options_invalid", Severity::Error, std::string("options.common_size must be a number from 1e-06 to 1e+06; got ") + text);
  }
  std::map<std::string, int> seen;  // label -> first mesh having it
  for (int m = 0; m < nm; ++m) {
    Mesh& mesh = c.meshes[m];
    if (mesh.name.empty()) mesh.name = "mesh " + std::to_string(m);
    const Status valid = validate_mesh(mesh);
    if (!valid) { add(c, "mesh_invalid", Severity::Error, valid.error().message, mesh.name); work[m].usable = false; continue; }
    if (const std::string why = coordinate_range_problem(mesh.V); !why.empty()) {
      add(c, "mesh_out_of_range", Severity::Error, mesh.name + " " + why, mesh.name);
      work[m].usable = false;
      continue;
    }
    if (!mesh.has_labels()) {
      add(c, "no_labels", Severity::Error, mesh.name + " has no face labels (give it a label file, or use OBJ groups / glTF primitives)", mesh.name);
      work[m].usable = false;
      continue;
    }
    // Readers with lines check names as they read; this holds for every source (glTF names, meshes given in memory).
    std::string bad_name;
    for (const std::string& n : mesh.label_names)
      if (bad_name.empty()) bad_name = label_name_problem(n);
    if (!bad_name.empty()) {
      add(c, "bad_label_name", Severity::Error, mesh.name + ": " + bad_name, mesh.name);
      work[m].usable = false;
      continue;
    }
    work[m].topology = build_topology(mesh);
    const ManifoldReport report = check_manifold(mesh, work[m].topology);
    c.info[m].closed_manifold = report.is_closed_manifold();
    c.info[m].genus = report.is_closed_manifold() ? report.genus() : -1;
    if (!report.is_closed_manifold()) {
      std::string d = report.describe(mesh.name);
      while (!d.empty() && d.back() == '\n') d.pop_back();
      add(c, "not_manifold", Severity::Warning, mesh.name + " is not a closed manifold; borders crossing these places are unusable: " + d, mesh.name);
    }
    const std::vector<EdgeFaceCrossing> crossings = edge_face_crossings(mesh.V, mesh.F);
    c.info[m].self_crossings = static_cast<int>(crossings.size());
    if (!crossings.empty())
      add(c, "input_self_crossing", Severity::Warning, mesh.name + " passes through itself: " + std::to_string(crossings.size()) +
                                    " edges cross a face (e.g. edge " + std::to_string(crossings[0].a) + "-" +
                                    std::to_string(crossings[0].b) + " through face " + std::to_string(crossings[0].face) +
                                    "); components cut from there will not print as one solid", mesh.name);
    for (const auto& n : mesh.label_names) seen.emplace(n, m);
  }
  auto check_known = [&](const std::string& what, const std::string& label) {
    if (seen.count(label)) return true;
    std::vector<std::string> known;
    for (const auto& [n, m] : seen) known.push_back(n);
    add(c, "manifest_unknown_label", Severity::Error, what + " names unknown label " + in_quotes(label) + " (the meshes' labels are: " + join(known) + ")");
    return false;
  };
  auto check_new_name = [&](const std::string& what, const std::string& name) {
    const std::string why = label_name_problem(name);
    if (!why.empty()) add(c, "manifest_invalid", Severity::Error, what + ": " + why);
    return why.empty();
  };
  for (const auto& [label, policy] : o.missing_labels) check_known("missing", label);
  std::map<std::string, std::string> rename;
  for (const auto& [from, to] : o.label_renames)
    if (check_known("rename", from) && check_new_name("rename " + in_quotes(shown_name(from)), to)) rename[from] = to;
  std::map<std::string, std::string> merge;
  for (const auto& [from, to] : o.label_merges) {
    const std::string f = rename.count(from) ? rename[from] : from, t = rename.count(to) ? rename[to] : to;
    bool ok = check_known("merge", from);
    ok = check_known("merge into", to) && ok;
    if (ok) merge[f] = t;
  }
  auto final_name = [&](std::string n) {
    if (rename.count(n)) n = rename[n];
    for (int guard = 0; guard < 64 && merge.count(n); ++guard) n = merge[n];
    return n;
  };
  for (const auto& [from, to] : rename)
    if (seen.count(to) && !merge.count(to))
      add(c, "manifest_rename_joins", Severity::Note, "rename " + in_quotes(from) + " -> " + in_quotes(to) + " joins an existing label " + in_quotes(to));
  for (const auto& [from, to] : merge) {
    add(c, "manifest_merge", Severity::Note, "label " + in_quotes(from) + " merged into " + in_quotes(final_name(to)) + " (manifest)");
    c.problems.back().label = from;
  }
  std::map<std::string, int> id;
  for (int m = 0; m < nm; ++m) {
    if (!work[m].usable) continue;
    const Mesh& mesh = c.meshes[m];
    work[m].labels.resize(mesh.num_faces());
    for (int f = 0; f < mesh.num_faces(); ++f) {
      const std::string n = final_name(mesh.label_names[mesh.labels(f)]);
      auto it = id.find(n);
      if (it == id.end()) {
        it = id.emplace(n, static_cast<int>(c.label_names.size())).first;
        c.label_names.push_back(n);
      }
      work[m].labels(f) = it->second;
    }
  }
}

// Stage 2: meshes sharing no label with the others; tiny patches; labels some meshes lack.
inline void label_policy(Collection& c, std::vector<collection_detail::Work>& work, const CollectionOptions& o) {
  using namespace collection_detail;
  const int nm = static_cast<int>(c.meshes.size());
  const int nl = static_cast<int>(c.label_names.size());
  auto present_in = [&](int m) {
    std::vector<char> p(nl, 0);
    for (int f = 0; f < work[m].labels.size(); ++f) p[work[m].labels(f)] = 1;
    return p;
  };
  int usable = 0;
  for (int m = 0; m < nm; ++m) usable += work[m].usable;
  if (usable > 1)
    for (int m = 0; m < nm; ++m) {
      if (!work[m].usable) continue;
      const auto mine = present_in(m);
      bool shared = false;
      for (int n = 0; n < nm && !shared; ++n) {
        if (n == m || !work[n].usable) continue;
        const auto theirs = present_in(n);
        for (int l = 0; l < nl; ++l) shared |= mine[l] && theirs[l];
      }
      if (!shared) {
        std::vector<std::string> names;
        for (int l = 0; l < nl; ++l)
          if (mine[l]) names.push_back(c.label_names[l]);
        add(c, "no_common_label", Severity::Error, c.meshes[m].name + " has no label in common with the other meshes (its labels: " +
                                    join(names) + "); is it from another collection?", c.meshes[m].name);
        work[m].usable = false;
      }
    }
  for (int m = 0; m < nm; ++m) {
    if (!work[m].usable) continue;
    const auto absorbed = absorb_small_patches(c.meshes[m], work[m].topology, work[m].labels, o.tiny_patch_faces);
    if (absorbed.empty()) continue;
    std::vector<std::string> what;
    for (const auto& a : absorbed)
      what.push_back(c.label_names[a.label] + " (" + std::to_string(a.faces) + " faces at face " + std::to_string(a.first_face) +
                     ") into " + c.label_names[a.into_label]);
    add(c, "tiny_patches_absorbed", Severity::Note, c.meshes[m].name + ": tiny patches absorbed into the surrounding label: " + join(what), c.meshes[m].name);
  }
  // The slots the input offers before any label is merged away: per label its usual patch count.
  {
    std::vector<std::map<int, int>> patch_counts(nl);  // per label: patch count -> meshes
    for (int m = 0; m < nm; ++m)
      if (work[m].usable) {
        Eigen::VectorXi patch;
        std::vector<int> per_label(nl, 0);
        for (int l : region_patches(work[m].topology, work[m].labels, patch)) ++per_label[l];
        for (int l = 0; l < nl; ++l)
          if (per_label[l] > 0 && per_label[l] <= o.instances.max_instances) ++patch_counts[l][per_label[l]];
      }
    c.input_slots = 0;
    for (const auto& counts : patch_counts) {
      int mode = 0, seen = 0;
      for (const auto& [k, n] : counts)
        if (n > seen) { mode = k; seen = n; }
      c.input_slots += mode;
    }
  }
  // Labels missing from some meshes, rarest first.
  std::set<int> decided;
  for (int round = 0; round < nl; ++round) {
    std::vector<int> count(nl, 0);
    std::vector<std::vector<char>> present(nm);
    for (int m = 0; m < nm; ++m) {
      if (!work[m].usable) continue;
      present[m] = present_in(m);
      for (int l = 0; l < nl; ++l) count[l] += present[m][l];
    }
    usable = 0;
    for (int m = 0; m < nm; ++m) usable += work[m].usable;
    int label = -1;
    for (int l = 0; l < nl; ++l)
      if (count[l] > 0 && count[l] < usable && !decided.count(l) && (label < 0 || count[l] < count[label])) label = l;
    if (label < 0) break;
    decided.insert(label);
    const std::string& name = c.label_names[label];
    std::vector<int> lacking;
    for (int m = 0; m < nm; ++m)
      if (work[m].usable && !present[m][label]) lacking.push_back(m);
    const std::string missing = in_quotes(name) + " is missing in " + join(mesh_names(c, lacking)) + " (" +
                                std::to_string(lacking.size()) + " of " + std::to_string(usable) + " meshes)";
    const auto given = o.missing_labels.find(name);
    if (is_optional(o, name, name) || (given != o.missing_labels.end() && given->second == MissingLabel::Optional)) {
      c.missing.push_back({name, MissingLabel::Optional, lacking});
      continue;
    }
    if (given != o.missing_labels.end() && given->second == MissingLabel::LeaveOut) {
      c.missing.push_back({name, MissingLabel::LeaveOut, lacking});
      continue;
    }
    if (given == o.missing_labels.end() && !o.merge_missing_labels) {
      add(c, "label_missing_unresolved", Severity::Error, "label " + missing + ": merge it into a neighbour, mark it optional or leave those meshes out of its neighbours");
      continue;
    }
    if (given == o.missing_labels.end()) {  // build_collection tries merging it next
      c.missing.push_back({name, MissingLabel::Optional, lacking});
      continue;
    }
    std::map<int, double> border_with;
    for (int m = 0; m < nm; ++m) {
      if (!work[m].usable || !present[m][label]) continue;
      for (const auto& [key, len] : shared_border_lengths(c.meshes[m], work[m].topology, work[m].labels))
        if (key.first == label || key.second == label) border_with[key.first == label ? key.second : key.first] += len;
    }
    int target = -1;
    for (const auto& [l, len] : border_with)
      if (target < 0 || len > border_with[target]) target = l;
    if (target < 0) {
      add(c, "label_missing_unmergeable", Severity::Error, "label " + missing + " and touches no other label, so it cannot be merged");
      continue;
    }
    add(c, "label_merged", Severity::Warning, "label " + missing + ": merged into " + in_quotes(c.label_names[target]) +
                                  " (the label it shares the longest border with) in every mesh; the kit has no " + name +
                                  " slot (name it under \"missing\" in a manifest to keep it)");
    c.problems.back().label = name;
    c.missing.push_back({name, MissingLabel::Merge, lacking});
    for (int m = 0; m < nm; ++m)
      if (work[m].usable)
        for (int f = 0; f < work[m].labels.size(); ++f)
          if (work[m].labels(f) == label) work[m].labels(f) = target;
  }
}

// Stage 3: per mesh transform into the shared frame (fit, given, or identity).
inline void align_meshes(Collection& c, std::vector<collection_detail::Work>& work, const CollectionOptions& o,
                         const std::vector<std::vector<RegionFeature>>& features) {
  using namespace collection_detail;
  const int nm = static_cast<int>(c.meshes.size());
  bool any_given = false;
  for (int m = 0; m < nm; ++m) any_given |= m < static_cast<int>(o.transforms.size()) && o.transforms[m].has_value();
  int ref = o.reference_mesh;
  if (ref >= nm || (ref >= 0 && !work[ref].usable)) {
    add(c, "reference_invalid", Severity::Error, "the reference mesh (number " + std::to_string(ref + 1) + " of the " + std::to_string(nm) +
                                " given) is not a usable mesh of the collection");
    ref = -1;
  }
  if (ref < 0)
    for (int m = 0; m < nm; ++m) {
      if (!work[m].usable) continue;
      const bool given = m < static_cast<int>(o.transforms.size()) && o.transforms[m].has_value();
      if (any_given ? given && ref < 0 : (ref < 0 || features[m].size() > features[ref].size())) ref = m;
    }
  if (ref < 0) return;
  c.info[ref].reference = true;
  std::vector<RegionMoments> shape(nm);
  for (int m = 0; m < nm; ++m)
    if (work[m].usable) shape[m] = shape_moments(c.meshes[m].V, c.meshes[m].F);
  Eigen::Matrix4d ref_T = Eigen::Matrix4d::Identity();
  if (any_given) ref_T = *o.transforms[ref];
  std::vector<RegionFeature> ref_features = features[ref];
  RegionMoments ref_shape = shape[ref];
  Similarity ref_sim;
  ref_sim.rotation = ref_T.topLeftCorner<3, 3>();
  ref_sim.translation = ref_T.topRightCorner<3, 1>();
  if (any_given) {  // fit the others straight into the given frame
    const double det = ref_T.topLeftCorner<3, 3>().determinant();
    ref_sim.scale = std::cbrt(std::abs(det));
    if (ref_sim.scale > 0) ref_sim.rotation /= ref_sim.scale;
    for (auto& f : ref_features) f.moments = transformed(f.moments, ref_sim);
    ref_shape = transformed(ref_shape, ref_sim);
  }
  for (int m = 0; m < nm; ++m) {
    if (!work[m].usable) continue;
    if (m < static_cast<int>(o.transforms.size()) && o.transforms[m].has_value()) {
      const Eigen::Matrix4d& T = *o.transforms[m];
      const double det = T.topLeftCorner<3, 3>().determinant();
      if (!(det > 0)) {
        add(c, "transform_invalid", Severity::Error, c.meshes[m].name + ": the given transform " +
                                    (det < 0 ? std::string("reflects (determinant < 0), which would turn the mesh inside out")
                                             : std::string("is singular")), c.meshes[m].name);
        continue;
      }
      c.transforms[m] = T;
      c.info[m].transform_given = true;
      continue;
    }
    if (!o.align || m == ref) continue;
    const AlignmentFit fit = fit_alignment(features[m], ref_features, shape[m], ref_shape, o.alignment);
    c.transforms[m] = fit.transform.matrix();
  }
  // The shared up/front frame and common size, unless the user fixed the frame.
  if (!o.align || any_given) {
    if (o.frame.up || o.frame.front)
      add(c, "frame_with_given_transforms", Severity::Error, std::string("\"up\" and \"front\" orient the aligned collection; with ") +
                                  (any_given ? "given mesh transforms" : "alignment off") +
                                  " the input's own frame is kept, so leave them out");
    for (int m = 0; m < nm; ++m) {
      if (!work[m].usable) continue;
      c.meshes[m].V = apply(c.transforms[m], c.meshes[m].V);
      if (const std::string why = coordinate_range_problem(c.meshes[m].V); !why.empty()) {
        add(c, "mesh_out_of_range", Severity::Error, c.meshes[m].name + " after its given transform " + why, c.meshes[m].name);
        work[m].usable = false;
      }
    }
    return;
  }
  std::vector<Mesh> aligned;
  CanonicalFrameOptions frame_options = o.frame;
  for (int m = 0; m < nm; ++m) {
    if (!work[m].usable) continue;
    if (m == ref) frame_options.reference = static_cast<int>(aligned.size());
    Mesh a;
    a.V = apply(c.transforms[m], c.meshes[m].V);
    a.F = c.meshes[m].F;
    a.labels = work[m].labels;
    aligned.push_back(std::move(a));
  }
  CanonicalFrame frame = canonical_frame(aligned, c.label_names, frame_options);
  {
    const Eigen::MatrixXd ref_V = apply(frame.transform.matrix() * c.transforms[ref], c.meshes[ref].V);
    const double diag = bounding_box_diagonal(ref_V);
    if (diag > 0) {
      frame.transform.scale = o.common_size / diag;
      frame.transform.translation *= frame.transform.scale;
    }
  }
  for (int m = 0; m < nm; ++m) {
    if (!work[m].usable) continue;
    c.transforms[m] = frame.transform.matrix() * c.transforms[m];
    c.meshes[m].V = apply(c.transforms[m], c.meshes[m].V);
  }
  add(c, "frame", Severity::Note, "frame: up from " + frame.up_from + ", front from " + frame.front_from +
                             ", left and right from the symmetry plane (" + c.meshes[ref].name +
                             " is the reference; a manifest's \"up\" and \"front\" fix them)");
  if (frame.up_from == "shape" || frame.front_from == "shape")
    add(c, "frame_guessed", Severity::Note, "the " + std::string(frame.up_from == "shape" ? "up" : "front") +
                               " direction was guessed from the shape (no label said where it is); instance names "
                               "may read mirrored, but they agree across meshes");
  if (frame.hints_disagree) {
    const double apart = std::acos(std::clamp(frame.hinted_up.normalized().y(), -1.0, 1.0)) * 180.0 / M_PI;
    add(c, "frame_hints_disagree", Severity::Warning, "the label hints point up " + std::to_string(static_cast<int>(std::lround(apart))) +
                                  "° away from the side " + c.meshes[ref].name +
                                  " clearly rests on; up is taken from how it rests (give \"up\" in the manifest "
                                  "to decide)");
  }
}

// Residual of every mesh's regions against the reference's, in aligned units.
inline void alignment_residuals(Collection& c, const std::vector<collection_detail::Work>& work,
                                const std::vector<std::vector<RegionFeature>>& aligned_features) {
  int ref = -1;
  for (size_t m = 0; m < c.info.size(); ++m)
    if (c.info[m].reference) ref = static_cast<int>(m);
  if (ref < 0) return;
  for (size_t m = 0; m < c.meshes.size(); ++m) {
    if (!work[m].usable) continue;
    double d2 = 0;
    int n = 0;
    for (const auto& a : aligned_features[m])
      for (const auto& b : aligned_features[ref])
        if (a.name == b.name) { d2 += (a.moments.centroid - b.moments.centroid).squaredNorm(); ++n; }
    c.info[m].residual = n ? std::sqrt(d2 / n) : 0.0;
  }
}

// Per mesh, per label: its patches and their aligned centroids.
struct LabelPatches {
  Eigen::VectorXi patch;                  // #F
  std::vector<int> patch_label;
  std::vector<Eigen::Vector3d> centroid;  // per patch
  std::vector<double> area_fraction;      // per patch: its share of the mesh's area
};

inline LabelPatches label_patches(const Mesh& mesh, const Topology& t, const Eigen::VectorXi& labels) {
  LabelPatches lp;
  lp.patch_label = region_patches(t, labels, lp.patch);
  // Area-weighted centroids only (no second moments: this runs for every label pass).
  std::vector<double> area(lp.patch_label.size(), 0.0);
  lp.centroid.assign(lp.patch_label.size(), Eigen::Vector3d::Zero());
  for (int f = 0; f < mesh.num_faces(); ++f) {
    const int p = lp.patch(f);
    if (p < 0) continue;
    const Eigen::Vector3d a = mesh.V.row(mesh.F(f, 0)), b = mesh.V.row(mesh.F(f, 1)), c = mesh.V.row(mesh.F(f, 2));
    const double A = 0.5 * (b - a).cross(c - a).norm();
    area[p] += A;
    lp.centroid[p] += A * (a + b + c) / 3.0;
  }
  double total = 0;
  for (size_t p = 0; p < area.size(); ++p) {
    if (area[p] > 0) lp.centroid[p] /= area[p];
    total += area[p];
  }
  lp.area_fraction.assign(area.size(), 0.0);
  for (size_t p = 0; p < area.size(); ++p)
    if (total > 0) lp.area_fraction[p] = area[p] / total;
  return lp;
}

// Which slot every face of every mesh belongs to, by slot name.
struct SlotAssignment {
  std::vector<std::string> names;          // slot names, in order of first use
  std::vector<Eigen::VectorXi> face_name;  // per mesh, #F index into names, -1 = in no slot
  std::set<std::string> absent;            // slots some mesh lacks an instance of (made optional)
};

namespace collection_detail {

// One label's instances, as the mesh they are named on has them.
struct InstanceReference {
  std::string label;
  std::vector<std::string> names;          // per instance, "" for a label's only one
  std::vector<Eigen::Vector3d> centroids;  // per instance
  std::vector<double> area_fraction;       // per instance: its patch's share of that mesh's area
  std::vector<std::set<int>> neighbours;   // per instance: the slot names of its named neighbours
  double spread2 = 0;                      // the squared largest distance between two instances
  std::string slot_name(int i) const { return names[i].empty() ? label : label + "." + names[i]; }
};

// The patches next to patch `p`: its run in `adjacent`, the sorted list of both orders of every
// adjacent pair, so matching stays linear in the adjacencies rather than scanning them per patch.
inline std::pair<std::vector<std::pair<int, int>>::const_iterator, std::vector<std::pair<int, int>>::const_iterator>
patch_neighbours(const std::vector<std::pair<int, int>>& adjacent, int p) {
  constexpr int lowest = std::numeric_limits<int>::min();
  return {std::lower_bound(adjacent.begin(), adjacent.end(), std::pair<int, int>{p, lowest}),
          std::lower_bound(adjacent.begin(), adjacent.end(), std::pair<int, int>{p + 1, lowest})};
}

// How one mesh's patches of a label stand for the reference instances.
struct PatchMatch {
  std::vector<int> instance;  // per patch of the label in this mesh: the instance it is, -1 none
  std::vector<int> joins;     // per patch: the neighbouring patch it joins (surplus or fused), -1 none
  std::vector<int> absent;    // the instances no patch of this mesh is
  bool bridging = false;      // a surplus or fused patch touches several other parts: none is named
};

// A patch at least this much larger than the instance it is nearest to covers several: touching
// instances painted as one patch (the legs and the strip between them).
constexpr double kFusedAreaRatio = 1.6;

// The instances of `label` as the patches `mine` of the mesh they are named on have them.
inline InstanceReference instance_reference(const std::string& label, const std::vector<int>& mine, const LabelPatches& lp,
                                            const std::vector<std::pair<int, int>>& adjacent,
                                            const std::vector<int>& patch_name, const InstanceOptions& options) {
  InstanceReference reference;
  reference.label = label;
  for (int p : mine) reference.centroids.push_back(lp.centroid[p]);
  reference.names = instance_names(reference.centroids, options);
  for (int p : mine) reference.area_fraction.push_back(lp.area_fraction[p]);
  for (const auto& a : reference.centroids)
    for (const auto& b : reference.centroids) reference.spread2 = std::max(reference.spread2, (a - b).squaredNorm());
  // Named neighbours of each reference instance: matching a mesh's patch to instance i is
  // cheaper for every already-named neighbour it shares with instance i.
  reference.neighbours.resize(mine.size());
  for (size_t i = 0; i < mine.size(); ++i) {
    const auto [first, last] = patch_neighbours(adjacent, mine[i]);
    for (auto it = first; it != last; ++it)
      if (patch_name[it->second] >= 0) reference.neighbours[i].insert(patch_name[it->second]);
  }
  return reference;
}

// Matches the patches `mine` of one mesh to the reference instances by position (a patch sharing
// an already named neighbour with an instance is nearer to it). With more patches than instances
// the unmatched ones join their only neighbour; with fewer, each patch is the instance it is
// nearest to, except one much larger than that instance, which is fused and joins its only
// neighbour; the instances no patch is are absent in this mesh.
inline PatchMatch match_patches(const InstanceReference& ref, const LabelPatches& lp, const std::vector<int>& mine,
                                const std::vector<std::pair<int, int>>& adjacent, const std::vector<int>& patch_name,
                                const InstanceOptions& options) {
  const int k = static_cast<int>(ref.centroids.size()), n = static_cast<int>(mine.size());
  Eigen::MatrixXd cost(k, n);
  for (int j = 0; j < n; ++j) {
    const auto [first, last] = patch_neighbours(adjacent, mine[j]);
    for (int i = 0; i < k; ++i) {
      cost(i, j) = (ref.centroids[i] - lp.centroid[mine[j]]).squaredNorm();
      for (auto it = first; it != last; ++it)
        if (patch_name[it->second] >= 0 && ref.neighbours[i].count(patch_name[it->second])) cost(i, j) -= 4 * ref.spread2;
    }
  }
  PatchMatch out;
  out.instance = match_instances(cost, options);
  out.joins.assign(n, -1);
  auto only_neighbour = [&](int p) {
    const auto [first, last] = patch_neighbours(adjacent, p);
    return last - first == 1 ? first->second : -1;  // `adjacent` holds each pair once per order
  };
  if (n < k)
    for (int j = 0; j < n; ++j)
      if (lp.area_fraction[mine[j]] > kFusedAreaRatio * ref.area_fraction[out.instance[j]]) out.instance[j] = -1;
  // A surplus or fused patch may join its neighbour only when it has exactly one: merging a
  // patch that bridges two slots would make them touch where no other mesh has them touch.
  for (int j = 0; j < n; ++j) {
    if (out.instance[j] >= 0) continue;
    out.joins[j] = only_neighbour(mine[j]);
    out.bridging = out.bridging || out.joins[j] < 0;
  }
  std::vector<char> stood_for(k, 0);
  for (int j = 0; j < n; ++j)
    if (out.instance[j] >= 0) stood_for[out.instance[j]] = 1;
  for (int i = 0; i < k; ++i)
    if (!stood_for[i]) out.absent.push_back(i);
  return out;
}

// Labels in breadth-first order from the single-instance ones (k: per label its usual patch
// count), so a foot is matched after the lower leg it hangs from and can follow it (positions
// alone confuse crossed legs).
inline std::vector<int> match_order(const std::vector<int>& k, const std::vector<LabelPatches>& lp,
                                    const std::vector<std::vector<std::pair<int, int>>>& adjacent) {
  const int nl = static_cast<int>(k.size()), nm = static_cast<int>(lp.size());
  // Per label, its neighbouring labels in the order the meshes' adjacencies first name them.
  std::vector<std::vector<int>> next_to(nl);
  std::set<std::pair<int, int>> seen;
  for (int m = 0; m < nm; ++m)
    for (const auto& [p, r] : adjacent[m]) {
      const int a = lp[m].patch_label[p], b = lp[m].patch_label[r];
      if (seen.insert({a, b}).second) next_to[a].push_back(b);
    }
  std::vector<int> order;
  std::vector<char> queued(nl, 0);
  for (int l = 0; l < nl; ++l)
    if (k[l] == 1) { order.push_back(l); queued[l] = 1; }
  for (size_t q = 0; q < order.size() || order.size() < static_cast<size_t>(nl); ++q) {
    if (q == order.size()) {  // a part not reachable from a single-instance label
      for (int l = 0; l < nl; ++l)
        if (!queued[l]) { order.push_back(l); queued[l] = 1; break; }
    }
    for (int b : next_to[order[q]])
      if (!queued[b]) { order.push_back(b); queued[b] = 1; }
  }
  return order;
}

}  // namespace collection_detail

// Stage 4: instances and slots. Per label the usual patch count k (the mode over meshes) defines
// k instances named on the reference mesh; other meshes' patches are matched by position
// (match_patches). A surplus patch joins its only neighbour (its label and slot); a mesh with
// fewer patches gives the instances they are, and the rest are absent in it (or, without
// keep_matched_instances, it is left out of that label's slots).
// `final` reports the findings and relabels surplus patches; otherwise this is a trial matching.
inline SlotAssignment label_slots(Collection& c, std::vector<collection_detail::Work>& work, const CollectionOptions& o,
                                  bool final) {
  using namespace collection_detail;
  const int nm = static_cast<int>(c.meshes.size());
  const int nl = static_cast<int>(c.label_names.size());
  std::vector<LabelPatches> lp(nm);
  std::vector<std::vector<int>> patch_name(nm);   // per patch: index into names, -1 none
  std::vector<std::vector<int>> surplus_into(nm); // per patch: the neighbour patch it joins, -1 none
  SlotAssignment out;
  std::map<std::string, int> name_id;
  auto id_of = [&](const std::string& n) {
    auto it = name_id.find(n);
    if (it == name_id.end()) { it = name_id.emplace(n, static_cast<int>(out.names.size())).first; out.names.push_back(n); }
    return it->second;
  };
  int ref = 0;
  for (int m = 0; m < nm; ++m) {
    if (c.info[m].reference) ref = m;
    if (!work[m].usable) continue;
    lp[m] = label_patches(c.meshes[m], work[m].topology, work[m].labels);
    patch_name[m].assign(lp[m].patch_label.size(), -1);
    surplus_into[m].assign(lp[m].patch_label.size(), -1);
  }
  // Per label: its patches in every mesh, the usual count k and the mesh its instances are named on.
  std::vector<std::vector<std::vector<int>>> patches(nl, std::vector<std::vector<int>>(nm));
  std::vector<std::map<int, int>> histogram(nl);
  std::vector<int> k(nl, 0), name_mesh(nl, -1);
  std::vector<std::vector<std::pair<int, int>>> adjacent(nm);  // per mesh: adjacent patch pairs
  for (int m = 0; m < nm; ++m) {
    if (!work[m].usable) continue;
    for (size_t p = 0; p < lp[m].patch_label.size(); ++p) patches[lp[m].patch_label[p]][m].push_back(static_cast<int>(p));
    for (const auto& [key, len] : shared_border_lengths(c.meshes[m], work[m].topology, lp[m].patch)) {
      adjacent[m].push_back(key);
      adjacent[m].push_back({key.second, key.first});
    }
    std::sort(adjacent[m].begin(), adjacent[m].end());
  }
  // A mesh whose label is fragmented into more patches than any part layout has gives none of
  // that label's slots: matching it would cost the square of its patches, for no slot at all.
  std::vector<std::vector<std::string>> fragmented(nl);
  for (int l = 0; l < nl; ++l)
    for (int m = 0; m < nm; ++m)
      if (static_cast<int>(patches[l][m].size()) > o.instances.max_instances) {
        fragmented[l].push_back(c.meshes[m].name + " has " + std::to_string(patches[l][m].size()));
        patches[l][m].clear();
      }
  for (int l = 0; l < nl; ++l) {
    for (int m = 0; m < nm; ++m)
      if (!patches[l][m].empty()) ++histogram[l][static_cast<int>(patches[l][m].size())];
    if (histogram[l].empty()) continue;
    k[l] = histogram[l].begin()->first;
    for (const auto& [count, meshes] : histogram[l])
      if (meshes > histogram[l][k[l]] || (meshes == histogram[l][k[l]] && static_cast<int>(patches[l][ref].size()) == count))
        k[l] = count;
    name_mesh[l] = static_cast<int>(patches[l][ref].size()) == k[l] ? ref : -1;
    for (int m = 0; m < nm && name_mesh[l] < 0; ++m)
      if (static_cast<int>(patches[l][m].size()) == k[l]) name_mesh[l] = m;
  }
  const std::vector<int> order = match_order(k, lp, adjacent);
  for (int l : order) {
    const std::string& label = c.label_names[l];
    if (final && !fragmented[l].empty())
      add(c, "fragmented_label", Severity::Warning, "label " + in_quotes(label) + " forms more than " +
                                    std::to_string(o.instances.max_instances) + " separate patches in a mesh (" +
                                    join(fragmented[l], "; ") + "): a triangle soup or a noisy segmentation, not parts, so " +
                                    (fragmented[l].size() == 1 ? "that mesh is" : "those meshes are") + " left out of the " +
                                    in_quotes(label) + " slots (weld its pieces, or paint the label as one connected patch)");
    if (histogram[l].empty()) continue;
    const int nmesh = name_mesh[l];
    const InstanceReference reference =
        instance_reference(label, patches[l][nmesh], lp[nmesh], adjacent[nmesh], patch_name[nmesh], o.instances);
    std::vector<std::string> fewer, more, bridging;
    for (int m = 0; m < nm; ++m) {
      const std::vector<int>& mine = patches[l][m];
      const int n = static_cast<int>(mine.size());
      if (n == 0) continue;
      if (n < k[l] && !o.keep_matched_instances.value_or(true)) {
        fewer.push_back(c.meshes[m].name + " has " + std::to_string(n));
        continue;
      }
      const PatchMatch match = match_patches(reference, lp[m], mine, adjacent[m], patch_name[m], o.instances);
      if (match.bridging) {
        bridging.push_back(c.meshes[m].name + " has " + std::to_string(n));
        continue;
      }
      std::vector<std::string> extra;
      for (int j = 0; j < n; ++j) {
        const int p = mine[j];
        if (match.instance[j] >= 0) {
          patch_name[m][p] = id_of(reference.slot_name(match.instance[j]));
          continue;
        }
        surplus_into[m][p] = match.joins[j];
        const int faces = static_cast<int>((lp[m].patch.array() == p).count());
        extra.push_back(std::to_string(faces) + "-face patch into " + in_quotes(c.label_names[lp[m].patch_label[match.joins[j]]]));
      }
      if (n < k[l]) {
        std::vector<std::string> lacks;
        for (int i : match.absent) {
          lacks.push_back(reference.slot_name(i));
          out.absent.insert(reference.slot_name(i));
        }
        fewer.push_back(c.meshes[m].name + " has " + std::to_string(n) +
                        (extra.empty() ? "" : " (a patch covering several joined its neighbour: the " + join(extra, ", ") + ")") +
                        " and gives no " + join(lacks));
      } else if (!extra.empty()) {
        more.push_back(c.meshes[m].name + " has " + std::to_string(n) + " (merged the unmatched " + join(extra, ", ") + ")");
      }
    }
    if (!final) continue;
    const std::string usual = "label " + in_quotes(label) + " usually forms " + std::to_string(k[l]) + " patch" +
                              (k[l] == 1 ? "" : "es") + " (in " + std::to_string(histogram[l][k[l]]) + " meshes), but ";
    if (!more.empty())
      add(c, "surplus_patches_merged", Severity::Note, usual + join(more, "; ") + ": the surplus patches joined the neighbour they share the longest border with");
    if (!fewer.empty() && !o.keep_matched_instances.value_or(true))
      add(c, "fused_patches", Severity::Warning, usual + join(fewer, "; ") + " (touching parts fused into one patch): " +
                                    (fewer.size() == 1 ? "that mesh is" : "those meshes are") + " left out of the " +
                                    in_quotes(label) + " slots");
    else if (!fewer.empty())
      add(c, "fewer_instances", Severity::Warning, usual + join(fewer, "; ") +
                                    ": those slots are optional, and a pick with that mesh's other parts leaves them empty");
    if (!bridging.empty())
      add(c, "surplus_patch_bridging", Severity::Warning, usual + join(bridging, "; ") + ", and a surplus patch touches several other parts, so it "
                                    "cannot simply join one: " + (bridging.size() == 1 ? "that mesh is" : "those meshes are") +
                                    " left out of the " + in_quotes(label) + " slots (or merge or split the patches in a manifest)");
  }
  for (int m = 0; m < nm; ++m) {
    if (!work[m].usable) { out.face_name.emplace_back(); continue; }
    Eigen::VectorXi fn = Eigen::VectorXi::Constant(c.meshes[m].num_faces(), -1);
    for (int f = 0; f < c.meshes[m].num_faces(); ++f) {
      int p = lp[m].patch(f);
      for (int guard = 0; guard < 8 && p >= 0 && surplus_into[m][p] >= 0; ++guard) p = surplus_into[m][p];
      if (p < 0) continue;
      fn(f) = patch_name[m][p];
      if (final) work[m].labels(f) = lp[m].patch_label[p];
    }
    out.face_name.push_back(std::move(fn));
  }
  return out;
}

namespace collection_detail {

// Why border b of mesh m is not one simple loop (mb is how it runs there): a pinch, several
// loops, a run into the mesh boundary (errors), or open arcs where a third slot meets both (a
// cycle of slots, a warning; counted in b.arc_meshes).
inline void report_border_shape(Collection& c, const Work& work, int m, const MeshBorder& mb, Border& b) {
  const std::vector<char> rim = rim_vertices(work.topology);
  const std::string& who = c.meshes[m].name;
  const std::string where = "border " + b.name + " of " + who;
  if (!mb.pinch_vertices.empty())
    add(c, "border_pinched", Severity::Error, where + " pinches through vertex " + std::to_string(mb.pinch_vertices[0]) +
                                " (the two slots touch there at a single vertex); relabel a face near it", who, b.name,
        mb.pinch_vertices[0]);
  if (mb.closed_chains.size() > 1) {
    std::vector<std::string> sizes;
    for (const auto& ch : mb.closed_chains) sizes.push_back(std::to_string(ch.size()));
    add(c, "border_separate_loops", Severity::Error, where + " forms " + std::to_string(mb.closed_chains.size()) + " separate loops (" +
                                join(sizes) + " vertices, the first through vertex " +
                                std::to_string(mb.closed_chains[1][0]) + "): the slots touch in several places",
        who, b.name, mb.closed_chains[1][0]);
  }
  for (const auto& ch : mb.open_chains) {
    const int end = ch.back();
    if (rim[ch.front()] || rim[end]) {
      add(c, "border_open", Severity::Error, where + " is not closed: it runs into the mesh boundary (or a non-manifold edge) at vertex " +
                                  std::to_string(rim[end] ? end : ch.front()), who, b.name, rim[end] ? end : ch.front());
    } else {
      // An open arc ends where a third slot meets both: the three slots form a cycle.
      std::set<int> third;
      for (int v : {ch.front(), end})
        for (int i = work.topology.vf_start[v]; i < work.topology.vf_start[v + 1]; ++i) {
          const int s = c.face_slot[m](work.topology.vf[i]);
          if (s != mb.slot_a && s != mb.slot_b) third.insert(s);
        }
      std::vector<std::string> names;
      for (int s : third) names.push_back(s >= 0 ? c.slots[s].name : std::string("(no slot)"));
      if (&ch == &mb.open_chains.front()) ++b.arc_meshes;
      add(c, "border_open_arc", Severity::Warning, where + " is an open arc from vertex " + std::to_string(ch.front()) + " to " +
                                    std::to_string(end) + ", not a loop: " + join(names) +
                                    " meets both slots there, so the slots form a cycle (needs §7.2 cyclic connectivity)",
          who, b.name, ch.front());
    }
  }
}

// Borders some meshes have and others (having both slots) lack: a contact most meshes lack is no
// border of the kit (the meshes with it give neither slot); has[border][mesh] says who has it.
inline void drop_minority_borders(Collection& c, const std::vector<Work>& work, const std::vector<std::vector<char>>& has) {
  const int nm = static_cast<int>(c.meshes.size());
  for (size_t id = 0; id < c.borders.size(); ++id) {
    const Border& b = c.borders[id];
    std::vector<int> with, without;
    for (int m = 0; m < nm; ++m) {
      if (!work[m].usable || c.face_slot[m].size() == 0) continue;
      const auto& sm_a = c.slots[b.slot_a].meshes, &sm_b = c.slots[b.slot_b].meshes;
      if (!std::binary_search(sm_a.begin(), sm_a.end(), m) || !std::binary_search(sm_b.begin(), sm_b.end(), m)) continue;
      (has[id][m] ? with : without).push_back(m);
    }
    const int both = static_cast<int>(with.size() + without.size());
    if (b.num_loops() == 0 && b.arc_meshes > 0 && 2 * b.arc_meshes >= both)
      add(c, "border_never_closed", Severity::Error, "border " + b.name + " has no closed loop in any mesh: in " + std::to_string(b.arc_meshes) +
                                    " of " + std::to_string(both) + " meshes it is an open arc where a third slot meets "
                                    "both; merge one of the three labels into another in a manifest", {}, b.name);
    if (without.empty()) continue;
    if (with.size() >= without.size()) {
      add(c, "border_missing", Severity::Warning, "border " + b.name + " is missing in " + join(mesh_names(c, without)) +
                                    ": the two slots do not touch there", {}, b.name);
      continue;
    }
    // A contact most meshes lack (a head on the torso where the others have a neck between) is
    // no border of the kit: those meshes give neither slot, and the rest of their parts stay.
    add(c, "minority_border", Severity::Warning, "border " + b.name + " exists only in " + join(mesh_names(c, with)) + " (" +
                                  std::to_string(with.size()) + " of " + std::to_string(both) +
                                  " meshes: the slots touch there but not in the others); " +
                                  (with.size() == 1 ? "that mesh gives" : "those meshes give") + " no " +
                                  c.slots[b.slot_a].name + " and no " + c.slots[b.slot_b].name + " component", {}, b.name);
    for (int m : with) {
      c.borders[id].loops[m].clear();
      leave_out_of_slot(c, m, b.slot_a);
      leave_out_of_slot(c, m, b.slot_b);
    }
    c.borders[id].arc_meshes = -1;  // marks it for removal below
  }
  c.borders.erase(std::remove_if(c.borders.begin(), c.borders.end(), [](const Border& b) { return b.arc_meshes < 0; }),
                  c.borders.end());
}

// Labels the manifest says to leave out: the meshes without them give none of the slots touching them.
inline void leave_out_lacking_meshes(Collection& c) {
  for (const MissingLabelDecision& d : c.missing) {
    if (d.policy != MissingLabel::LeaveOut) continue;
    std::set<int> touching;
    for (const Border& b : c.borders) {
      const bool a_is = c.slots[b.slot_a].label == d.label, b_is = c.slots[b.slot_b].label == d.label;
      if (a_is != b_is) touching.insert(a_is ? b.slot_b : b.slot_a);
    }
    for (int m : d.lacking) {
      std::vector<std::string> names;
      for (int s : touching)
        if (leave_out_of_slot(c, m, s)) names.push_back(c.slots[s].name);
      if (!names.empty())
        add(c, "optional_label_missing", Severity::Warning, c.meshes[m].name + " has no " + d.label + ", so (as the manifest says) it gives no " +
                                      join(names) + " component", c.meshes[m].name);
    }
  }
}

// The slot graph: adjacency, which optional slots every pick needs, components, and a cycle basis
// from a breadth-first spanning forest.
inline void slot_graph(Collection& c) {
  const int ns = static_cast<int>(c.slots.size());
  SlotGraph& g = c.graph;
  g.adjacency.assign(ns, {});
  for (const auto& b : c.borders) {
    g.adjacency[b.slot_a].push_back(b.slot_b);
    g.adjacency[b.slot_b].push_back(b.slot_a);
  }
  for (auto& a : g.adjacency) std::sort(a.begin(), a.end());
  // An optional slot every pick needs (a neck between the torso and the head: without it they do
  // not join) is not optional.
  for (int s = 0; s < ns; ++s) {
    if (!c.slots[s].optional) continue;
    std::vector<char> reached(ns, 0);
    std::vector<int> queue;
    for (int t = 0; t < ns && queue.empty(); ++t)
      if (t != s && !c.slots[t].optional) queue.push_back(t);
    if (queue.empty()) continue;
    reached[queue[0]] = 1;
    for (size_t q = 0; q < queue.size(); ++q)
      for (int w : g.adjacency[queue[q]])
        if (w != s && !reached[w]) { reached[w] = 1; queue.push_back(w); }
    for (int t = 0; t < ns; ++t)
      if (!c.slots[t].optional && !reached[t]) c.slots[s].optional = false;
  }
  std::vector<int> parent(ns, -2), depth(ns, 0);
  for (int root = 0; root < ns; ++root) {
    if (parent[root] != -2) continue;
    ++g.components;
    parent[root] = -1;
    std::vector<int> queue{root};
    for (size_t q = 0; q < queue.size(); ++q)
      for (int w : g.adjacency[queue[q]])
        if (parent[w] == -2) { parent[w] = queue[q]; depth[w] = depth[queue[q]] + 1; queue.push_back(w); }
  }
  for (const auto& b : c.borders) {
    const int a = b.slot_a, d = b.slot_b;
    if (parent[a] == d || parent[d] == a) continue;
    std::vector<int> up_a{a}, up_d{d};
    while (up_a.back() != up_d.back()) {
      if (depth[up_a.back()] >= depth[up_d.back()]) up_a.push_back(parent[up_a.back()]);
      else up_d.push_back(parent[up_d.back()]);
    }
    up_d.pop_back();
    std::vector<int> cycle = up_a;
    cycle.insert(cycle.end(), up_d.rbegin(), up_d.rend());
    g.cycles.push_back(cycle);
    std::vector<std::string> names;
    for (int s : cycle) names.push_back(c.slots[s].name);
    add(c, "slot_cycle", Severity::Note, "slots " + join(names) + " form a cycle (each touches the next and the last touches the "
                                  "first); the build closes it (§7.2): in every mesh the loops along it move as one rigid body, "
                                  "so any pick of these slots fits together all round");
  }
  if (g.components > 1) {
    std::vector<std::string> names;
    for (int s = 0; s < ns; ++s)
      if (parent[s] == -1 && s != 0) names.push_back(c.slots[s].name);
    add(c, "slot_graph_disconnected", Severity::Error, "the slot graph falls apart into " + std::to_string(g.components) +
                                " pieces: no border connects " + join(names) + " to " + c.slots[0].name);
  }
}

}  // namespace collection_detail

// Stage 5: borders of every mesh, their problems, and the slot graph.
inline void collection_borders(Collection& c, const std::vector<collection_detail::Work>& work) {
  using namespace collection_detail;
  const int nm = static_cast<int>(c.meshes.size());
  std::map<std::pair<int, int>, int> border_id;
  std::vector<std::vector<MeshBorder>> per_mesh(nm);
  for (int m = 0; m < nm; ++m) {
    if (!work[m].usable) continue;
    per_mesh[m] = mesh_borders(c.meshes[m], work[m].topology, c.face_slot[m]);
    for (const auto& mb : per_mesh[m]) border_id.emplace(std::make_pair(mb.slot_a, mb.slot_b), 0);
  }
  for (auto& [key, id] : border_id) {
    id = static_cast<int>(c.borders.size());
    Border b;
    b.slot_a = key.first;
    b.slot_b = key.second;
    b.name = c.slots[key.first].name + "|" + c.slots[key.second].name;
    b.loops.assign(nm, {});
    c.borders.push_back(std::move(b));
  }
  std::vector<std::vector<char>> has(c.borders.size(), std::vector<char>(nm, 0));
  for (int m = 0; m < nm; ++m) {
    if (!work[m].usable) continue;
    for (auto& mb : per_mesh[m]) {
      const int id = border_id[{mb.slot_a, mb.slot_b}];
      has[id][m] = 1;
      if (mb.is_simple_loop()) c.borders[id].loops[m] = std::move(mb.closed_chains[0]);
      else report_border_shape(c, work[m], m, mb, c.borders[id]);
    }
  }
  drop_minority_borders(c, work, has);
  leave_out_lacking_meshes(c);
  slot_graph(c);
}

// Stage 6: every mesh's painted §7.3 vertex weights, from given values or from region rules
// evaluated on its final labels (after renames, merges and absorbed patches).
inline void collection_vertex_weights(Collection& c, const std::vector<collection_detail::Work>& work,
                                      const CollectionOptions& o) {
  using namespace collection_detail;
  const int nm = static_cast<int>(c.meshes.size());
  c.vertex_weights.assign(nm, Eigen::VectorXd());
  const int given_count = static_cast<int>(o.vertex_weights.size()), own_count = static_cast<int>(o.mesh_region_weights.size());
  if (given_count != 0 && given_count != nm)
    add(c, "weights_count", Severity::Error, std::to_string(given_count) + " vertex weight vectors for " + std::to_string(nm) + " meshes");
  if (own_count != 0 && own_count != nm)
    add(c, "region_weights_count", Severity::Error, std::to_string(own_count) + " sets of region weight rules for " + std::to_string(nm) + " meshes");
  // A rule for a label no face carries any more would silently do nothing.
  std::set<std::string> present;
  for (int m = 0; m < nm; ++m)
    if (work[m].usable)
      for (int f = 0; f < work[m].labels.size(); ++f) present.insert(c.label_names[work[m].labels(f)]);
  auto rules_valid = [&](const std::map<std::string, double>& rules, const std::string& whose, const std::string& mesh) {
    bool valid = true;
    for (const auto& [label, w] : rules) {
      if (!is_vertex_weight(w)) {
        std::string shown;
        io_detail::append_double(shown, w);
        add(c, "region_weight_invalid", Severity::Error, whose + " gives label " + in_quotes(label) + " the weight " + shown +
                                    "; weights must be finite and >= 0", mesh);
        valid = false;
      }
      if (!present.count(label)) {
        add(c, "region_weight_unknown_label", Severity::Error, whose + " names label " + in_quotes(label) + ", which no mesh has (the collection's labels: " +
                                    join(std::vector<std::string>(present.begin(), present.end())) + ")", mesh);
        valid = false;
      }
    }
    return valid;
  };
  const bool shared_valid = rules_valid(o.region_weights, "region_weights", {});
  for (int m = 0; m < nm; ++m) {
    if (!work[m].usable) continue;
    const Mesh& mesh = c.meshes[m];
    const Eigen::VectorXd given = m < given_count ? o.vertex_weights[m] : Eigen::VectorXd();
    const std::map<std::string, double> own = m < own_count ? o.mesh_region_weights[m] : std::map<std::string, double>();
    if (!rules_valid(own, "region_weights of " + mesh.name, mesh.name)) continue;
    if (given.size() > 0) {
      if (!own.empty()) {
        add(c, "weights_both_given", Severity::Error, mesh.name + ": both per-vertex weights and region_weights rules are given; keep one", mesh.name);
        continue;
      }
      if (given.size() != mesh.num_vertices()) {
        add(c, "vertex_weights_count", Severity::Error, mesh.name + ": " + std::to_string(given.size()) + " vertex weights for " +
                                    std::to_string(mesh.num_vertices()) + " vertices", mesh.name);
        continue;
      }
      const Eigen::Index bad = std::find_if_not(given.data(), given.data() + given.size(), is_vertex_weight) - given.data();
      if (bad < given.size()) {
        add(c, "vertex_weight_invalid", Severity::Error, mesh.name + ": the weight of vertex " + std::to_string(bad) + " must be finite and >= 0",
            mesh.name, {}, static_cast<int>(bad));
        continue;
      }
      c.vertex_weights[m] = given.cwiseMax(kMinimumVertexWeight);
      c.info[m].vertex_weights = VertexWeightSource::File;
      continue;
    }
    std::map<std::string, double> rules = own;  // insert keeps the mesh's own rule for a label
    rules.insert(o.region_weights.begin(), o.region_weights.end());
    if (rules.empty() || !shared_valid) continue;
    c.vertex_weights[m] = region_vertex_weights(mesh, rules).cwiseMax(kMinimumVertexWeight);
    c.info[m].vertex_weights = VertexWeightSource::Rules;
  }
}

// Per mesh a unique id, the kit's name for it: its file name without folder and extension
// ("dir/m.off" -> "m"). Where two meshes would get one id, each of those takes its name's folders
// too ("a/m.off", "b/m.off" -> "a_m", "b_m"), and a clash left after that an index ("m", "m-2").
namespace collection_detail {

inline std::string without_extension(std::string s) {
  const size_t slash = s.find_last_of("/\\"), dot = s.find_last_of('.');
  if (dot != std::string::npos && (slash == std::string::npos ? dot > 0 : dot > slash + 1)) s.resize(dot);
  return s;
}

inline std::string file_stem(const std::string& name) { return without_extension(file_name_of(name)); }

}  // namespace collection_detail

inline std::vector<std::string> mesh_ids(const std::vector<Mesh>& meshes) {
  using namespace collection_detail;
  std::vector<std::string> ids;
  std::map<std::string, int> count;
  for (const Mesh& mesh : meshes) ++count[file_stem(mesh.name)];
  for (size_t m = 0; m < meshes.size(); ++m) {
    const std::string& name = meshes[m].name;
    ids.push_back(name.empty() ? "mesh " + std::to_string(m) : file_stem(name));
    if (count[ids.back()] < 2) continue;
    ids.back() = without_extension(name);
    for (char& ch : ids.back())
      if (ch == '/' || ch == '\\') ch = '_';
  }
  return unique_file_names(ids);
}

// One pass of the whole build; build_collection may repeat it with more merges.
// Stage 3b: the alignment fitted again on instance centroids (more, and non-collinear: four legs
// pin the rotation); input: every mesh's input coordinates.
inline void refit_on_instances(Collection& c, std::vector<collection_detail::Work>& work, const CollectionOptions& o,
                               const std::vector<Eigen::MatrixXd>& input) {
  using namespace collection_detail;
  const int nm = static_cast<int>(c.meshes.size());
  const SlotAssignment first = label_slots(c, work, o, false);
  int ref = -1;
  for (int m = 0; m < nm; ++m)
    if (c.info[m].reference) ref = m;
  if (ref < 0 || !work[ref].usable) return;  // no reference to fit to (an error says why)
  const std::vector<RegionFeature> ref_features =
      region_features(c.meshes[ref].V, c.meshes[ref].F, first.face_name[ref], first.names);
  const RegionMoments ref_shape = shape_moments(c.meshes[ref].V, c.meshes[ref].F);
  for (int m = 0; m < nm; ++m) {
    if (!work[m].usable || m == ref) continue;
    const Eigen::MatrixXi& F = c.meshes[m].F;
    const AlignmentFit fit = fit_alignment(region_features(input[m], F, first.face_name[m], first.names),
                                           ref_features, shape_moments(input[m], F), ref_shape, o.alignment);
    c.transforms[m] = fit.transform.matrix();
    c.meshes[m].V = apply(c.transforms[m], input[m]);
  }
}

// Where a slot meets a vertex of mesh m in two sectors, the fewest faces there change slot
// (pinch_repair.hpp); each repair is a note naming the vertex and the faces.
inline void repair_mesh_pinches(Collection& c, collection_detail::Work& work, int m) {
  using namespace collection_detail;
  for (const PinchRepair& r : repair_pinches(c.meshes[m].F, work.topology, c.face_slot[m])) {
    const int label = label_id_of(c, c.slots[r.to_slot].label);
    for (int f : r.faces) work.labels(f) = label;
    std::vector<std::string> faces;
    for (int f : r.faces) faces.push_back(std::to_string(f));
    const std::string from = r.from_slot >= 0 ? c.slots[r.from_slot].name : std::string("(no slot)");
    const std::string& to = c.slots[r.to_slot].name;
    add(c, "pinch_repaired", Severity::Note, c.meshes[m].name + ": " + to + " met vertex " + std::to_string(r.vertex) + " twice, on both sides of " +
                               from + " (parts touching at a single vertex, or a border through itself); " +
                               std::to_string(r.faces.size()) + " face(s) of " + from + " there became " + to + " (faces " +
                               join(faces) + ")", c.meshes[m].name, {}, r.vertex);
  }
}

// Stage 4b: the slots, every slot name some mesh has, sorted (or in the manifest's order), each
// face's slot, pinches repaired, and which meshes give each slot.
inline void collection_slots(Collection& c, std::vector<collection_detail::Work>& work, const CollectionOptions& o,
                             const SlotAssignment& assignment) {
  using namespace collection_detail;
  const int nm = static_cast<int>(c.meshes.size());
  std::set<std::string> found;
  std::map<std::string, std::string> slot_label;
  for (int m = 0; m < nm; ++m) {
    if (!work[m].usable) continue;
    for (int f = 0; f < c.meshes[m].num_faces(); ++f) {
      const int n = assignment.face_name[m](f);
      if (n < 0) continue;
      found.insert(assignment.names[n]);
      slot_label[assignment.names[n]] = c.label_names[work[m].labels(f)];
    }
  }
  std::vector<std::string> order(found.begin(), found.end());
  if (!o.slots.empty()) {
    std::vector<std::string> unknown, unlisted;
    for (const auto& s : o.slots)
      if (!found.count(s)) unknown.push_back(s);
    for (const auto& s : order)
      if (std::find(o.slots.begin(), o.slots.end(), s) == o.slots.end()) unlisted.push_back(s);
    if (!unknown.empty())
      add(c, "manifest_unknown_slots", Severity::Error, "the manifest's slot list names slots no mesh has: " + join(unknown) + " (found: " + join(order) + ")");
    if (!unlisted.empty())
      add(c, "manifest_unlisted_slots", Severity::Error, "the manifest's slot list leaves out slots the meshes have: " + join(unlisted));
    if (unknown.empty() && unlisted.empty()) order = o.slots;
  }
  for (const auto& opt : o.optional_slots)
    if (!found.count(opt) && std::none_of(slot_label.begin(), slot_label.end(), [&](const auto& kv) { return kv.second == opt; }))
      add(c, "optional_unknown", Severity::Error, "optional names " + in_quotes(opt) + ", which is neither a slot nor a label (slots: " + join(order) + ")");
  std::vector<int> slot_of_name(assignment.names.size(), -1);
  for (const auto& name : order) {
    Slot s;
    s.name = name;
    s.label = slot_label[name];
    s.instance = name.size() > s.label.size() ? name.substr(s.label.size() + 1) : std::string();
    s.optional = is_optional(o, s.label, name) || assignment.absent.count(name) > 0 ||
                 std::any_of(c.missing.begin(), c.missing.end(), [&](const MissingLabelDecision& d) {
                   return d.label == s.label && d.policy == MissingLabel::Optional;
                 });
    const auto it = std::find(assignment.names.begin(), assignment.names.end(), name);
    slot_of_name[it - assignment.names.begin()] = static_cast<int>(c.slots.size());
    c.slots.push_back(s);
  }
  const auto optional_slots = std::count_if(c.slots.begin(), c.slots.end(), [](const Slot& s) { return s.optional; });
  if (optional_slots > kMaxOptionalSlots)
    add(c, "too_many_optional", Severity::Error, std::to_string(optional_slots) + " optional slots: a kit counts its combinations with at most " +
                                std::to_string(kMaxOptionalSlots) + "; merge some labels in a manifest (\"missing\": {\"label\": \"merge\"})");
  c.face_slot.assign(nm, Eigen::VectorXi());
  for (int m = 0; m < nm; ++m) {
    c.meshes[m].label_names = c.label_names;
    if (!work[m].usable) continue;
    c.face_slot[m] = Eigen::VectorXi::Constant(c.meshes[m].num_faces(), -1);
    for (int f = 0; f < c.meshes[m].num_faces(); ++f) {
      const int n = assignment.face_name[m](f);
      if (n >= 0 && slot_of_name[n] >= 0) c.face_slot[m](f) = slot_of_name[n];
    }
    repair_mesh_pinches(c, work[m], m);
    c.meshes[m].labels = work[m].labels;  // after the pinch repairs, which change some
    std::set<int> provided;
    for (int f = 0; f < c.meshes[m].num_faces(); ++f)
      if (c.face_slot[m](f) >= 0) provided.insert(c.face_slot[m](f));
    for (int s : provided) c.slots[s].meshes.push_back(m);
  }
  for (const auto& s : c.slots) {
    std::vector<int> lacking;
    for (int m = 0; m < nm; ++m)
      if (work[m].usable && !std::binary_search(s.meshes.begin(), s.meshes.end(), m)) lacking.push_back(m);
    if (!lacking.empty() && s.optional)
      add(c, "slot_absent", Severity::Note, "slot " + s.name + " is absent in " + join(mesh_names(c, lacking)) + " (their meshes lack it)");
  }
}

inline Expected<Collection> build_collection_once(std::vector<Mesh> meshes, const CollectionOptions& o,
                                                  const Progress& progress) {
  using namespace collection_detail;
  Collection c;
  c.name = o.name;
  const int nm = static_cast<int>(meshes.size());
  c.meshes = std::move(meshes);
  c.transforms.assign(nm, Eigen::Matrix4d::Identity());
  c.info.resize(nm);
  const std::vector<std::string> ids = mesh_ids(c.meshes);
  for (int m = 0; m < nm; ++m) {
    c.info[m].source = c.meshes[m].name;
    c.info[m].id = ids[m];
    if (!c.meshes[m].name.empty() && ids[m] != file_stem(c.meshes[m].name))
      add(c, "mesh_renamed", Severity::Note, c.meshes[m].name + " is mesh " + ids[m] + " in the kit: another mesh has the same file name",
          c.meshes[m].name);
  }
  c.weights.assign(nm, 1.0);
  if (nm == 0) {
    add(c, "no_meshes", Severity::Error, "the collection has no meshes");
    return c;
  }
  if (!o.weights.empty() && static_cast<int>(o.weights.size()) != nm)
    add(c, "mesh_weights_count", Severity::Error, std::to_string(o.weights.size()) + " weights for " + std::to_string(nm) + " meshes");
  for (int m = 0; m < nm && m < static_cast<int>(o.weights.size()); ++m) {
    if (o.weights[m] >= 0 && o.weights[m] <= 1) c.weights[m] = o.weights[m];
    else add(c, "mesh_weight_invalid", Severity::Error, c.meshes[m].name + ": weight " + std::to_string(o.weights[m]) + " is outside [0, 1]", c.meshes[m].name);
  }
  if (!o.transforms.empty() && static_cast<int>(o.transforms.size()) != nm)
    add(c, "transforms_count", Severity::Error, std::to_string(o.transforms.size()) + " transforms for " + std::to_string(nm) + " meshes");
  std::vector<Work> work(nm);
  collection_labels(c, work, o);
  ICOMP_TRY(progress.report("collection", 0.1));
  label_policy(c, work, o);
  ICOMP_TRY(progress.report("collection", 0.2));

  // Align on label centroids, name instances, then refit on instance centroids (more, and
  // non-collinear: four legs pin the rotation) and match instances afresh.
  std::vector<std::vector<RegionFeature>> features(nm);
  for (int m = 0; m < nm; ++m)
    if (work[m].usable) features[m] = region_features(c.meshes[m].V, c.meshes[m].F, work[m].labels, c.label_names);
  std::vector<Eigen::MatrixXd> input(nm);  // input coordinates, for the refit
  for (int m = 0; m < nm; ++m) input[m] = c.meshes[m].V;
  align_meshes(c, work, o, features);
  ICOMP_TRY(progress.report("collection", 0.4));
  const bool refit = o.align && std::none_of(o.transforms.begin(), o.transforms.end(), [](const auto& t) { return t.has_value(); });
  if (refit) refit_on_instances(c, work, o, input);
  const SlotAssignment assignment = label_slots(c, work, o, true);
  ICOMP_TRY(progress.report("collection", 0.6));

  collection_slots(c, work, o, assignment);
  ICOMP_TRY(progress.report("collection", 0.7));

  std::vector<std::vector<RegionFeature>> final_features(nm);
  for (int m = 0; m < nm; ++m)
    if (work[m].usable) {
      std::vector<std::string> names;
      for (const auto& s : c.slots) names.push_back(s.name);
      final_features[m] = region_features(c.meshes[m].V, c.meshes[m].F, c.face_slot[m], names);
    }
  alignment_residuals(c, work, final_features);
  collection_borders(c, work);
  collection_vertex_weights(c, work, o);
  ICOMP_TRY(progress.report("collection", 1.0));
  return c;
}

namespace collection_detail {

// When three single-instance slots meet along open arcs in most meshes (a face, its hair and the
// neck), no individual loop exists between them. The merge a user would make: the cycle's slot
// with the fewest borders (then the fewest faces) joins the cycle neighbour it shares the longest
// border with. Returns false when no such border is left.
inline bool merge_for_arcs(const Collection& c, CollectionOptions& o, std::string& note) {
  for (const auto& b : c.borders) {
    int both = 0;  // meshes having both slots
    for (int m : c.slots[b.slot_a].meshes) both += std::binary_search(c.slots[b.slot_b].meshes.begin(), c.slots[b.slot_b].meshes.end(), m);
    // Only where most meshes have the arc: a contact one mesh alone has is that mesh's problem.
    if (b.num_loops() > 0 || b.arc_meshes == 0 || 2 * b.arc_meshes < both) continue;
    for (const auto& cycle : c.graph.cycles) {
      if (std::find(cycle.begin(), cycle.end(), b.slot_a) == cycle.end() ||
          std::find(cycle.begin(), cycle.end(), b.slot_b) == cycle.end())
        continue;
      auto faces_of = [&](int s) {
        int64_t n = 0;
        for (size_t m = 0; m < c.face_slot.size(); ++m)
          for (int f = 0; f < c.face_slot[m].size(); ++f) n += c.face_slot[m](f) == s;
        return n;
      };
      int pick = -1;
      for (int s : cycle) {
        if (!c.slots[s].instance.empty()) continue;
        if (pick < 0 || c.graph.adjacency[s].size() < c.graph.adjacency[pick].size() ||
            (c.graph.adjacency[s].size() == c.graph.adjacency[pick].size() && faces_of(s) < faces_of(pick)))
          pick = s;
      }
      if (pick < 0) return false;
      const int label = label_id_of(c, c.slots[pick].label);
      std::map<int, double> along;
      for (size_t m = 0; m < c.meshes.size(); ++m) {
        if (c.meshes[m].labels.size() != c.meshes[m].num_faces()) continue;
        const Topology t = build_topology(c.meshes[m]);
        for (const auto& [key, len] : shared_border_lengths(c.meshes[m], t, c.meshes[m].labels))
          if (key.first == label || key.second == label) along[key.first == label ? key.second : key.first] += len;
      }
      int target = -1;
      for (int s : cycle) {
        const int l = label_id_of(c, c.slots[s].label);
        if (s == pick || !c.slots[s].instance.empty() || !along.count(l)) continue;
        if (target < 0 || along[l] > along[label_id_of(c, c.slots[target].label)]) target = s;
      }
      if (target < 0 || o.label_merges.count(c.slots[pick].label)) return false;
      o.label_merges[c.slots[pick].label] = c.slots[target].label;
      note = "border " + b.name + " had no closed loop in any mesh (its slots meet along open arcs): label " +
             in_quotes(c.slots[pick].label) + " was merged into " + in_quotes(c.slots[target].label) +
             " in every mesh (the slot of that cycle with the fewest borders and faces, into the neighbour it "
             "shares the longest border with); name another merge in a manifest to choose differently";
      return true;
    }
  }
  return false;
}

}  // namespace collection_detail

namespace collection_detail {

// build_collection_once, again with a merge while a cycle of slots meets along open arcs.
inline Expected<Collection> build_merging_arcs(const std::vector<Mesh>& meshes, CollectionOptions options,
                                               const Progress& progress) {
  std::vector<std::string> notes, merged;
  for (int round = 0;; ++round) {
    ICOMP_TRY_ASSIGN(Collection c, build_collection_once(meshes, options, progress));
    std::string note;
    const CollectionOptions before = options;
    if (round < 4 && options.merge_missing_labels && merge_for_arcs(c, options, note)) {
      notes.push_back(note);
      for (const auto& [from, to] : options.label_merges)
        if (!before.label_merges.count(from)) merged.push_back(from);
      continue;
    }
    // The automatic merges are explained by their own warnings, not as manifest merges.
    for (const auto& from : merged)
      c.problems.erase(std::remove_if(c.problems.begin(), c.problems.end(), [&](const Problem& p) {
                         return p.kind == "manifest_merge" && p.label == from;
                       }), c.problems.end());
    for (auto it = notes.rbegin(); it != notes.rend(); ++it)
      c.problems.insert(c.problems.begin(), collection_problem("label_merged", Severity::Warning, *it));
    return c;
  }
}

// What a kit keeps, to compare label policies: components first, then combinations.
inline std::pair<size_t, std::uint64_t> kept_by(const Collection& c) {
  if (!c.buildable()) return {0, 0};
  const KitPrediction p = predict_kit(c);
  return {p.kit.components.size(), p.combinations};
}

}  // namespace collection_detail

// The whole collection from labelled meshes (names as given; aligned copies are returned). Under
// the default policy a cycle of slots meeting along open arcs is resolved by a merge, and each
// label some meshes lack (not named in `missing_labels` or `optional_slots`) is made optional or
// merged into its neighbour, whichever keeps more components, then more combinations (counted
// on the collection's predicted kit, kit_prediction.hpp; rarest label first).
inline Expected<Collection> build_collection(std::vector<Mesh> meshes, const CollectionOptions& o,
                                             const Progress& progress = {}) {
  using namespace collection_detail;
  CollectionOptions options = o;
  ICOMP_TRY_ASSIGN(Collection best, build_merging_arcs(meshes, options, progress));
  if (!o.merge_missing_labels) return best;
  std::pair<size_t, std::uint64_t> best_kept = kept_by(best);
  std::vector<std::string> notes;
  auto said = [](const std::pair<size_t, std::uint64_t>& k) {
    return std::to_string(k.first) + " components, " + std::to_string(k.second) + " combinations";
  };
  const std::vector<MissingLabelDecision> decisions = best.missing;
  for (const MissingLabelDecision& d : decisions) {
    if (d.policy != MissingLabel::Optional || o.missing_labels.count(d.label) || is_optional(o, d.label, d.label)) continue;
    CollectionOptions trial = options;
    trial.missing_labels[d.label] = MissingLabel::Merge;
    ICOMP_TRY_ASSIGN(Collection merged, build_merging_arcs(meshes, trial, progress));
    const std::pair<size_t, std::uint64_t> merged_kept = kept_by(merged);
    const bool merge = merged_kept > best_kept;
    notes.push_back("label " + in_quotes(d.label) + " is missing in " + std::to_string(d.lacking.size()) + " of " +
                    std::to_string(meshes.size()) + " meshes: " +
                    (merge ? "merged into its neighbour (" + said(merged_kept) + ", against " + said(best_kept) + " with it optional)"
                           : "kept, the meshes without it giving what they can (" + said(best_kept) + ", against " +
                                 said(merged_kept) + " merging it into its neighbour)"));
    options.missing_labels[d.label] = merge ? MissingLabel::Merge : MissingLabel::Optional;
    if (merge) {
      best = std::move(merged);
      best_kept = merged_kept;
    }
  }
  if (!o.keep_matched_instances && std::any_of(best.problems.begin(), best.problems.end(),
                                              [](const Problem& p) { return p.kind == "fewer_instances"; })) {
    CollectionOptions trial = options;
    trial.keep_matched_instances = false;
    ICOMP_TRY_ASSIGN(Collection left_out, build_merging_arcs(meshes, trial, progress));
    const std::pair<size_t, std::uint64_t> left_out_kept = kept_by(left_out);
    const bool leave_out = left_out_kept > best_kept;
    const std::string choice =
        leave_out ? "left out of that label's slots (" + said(left_out_kept) + ", against " + said(best_kept) + " giving the instances they have)"
                  : "they give the instances they have (" + said(best_kept) + ", against " + said(left_out_kept) +
                        " leaving them out of that label's slots)";
    if (leave_out) {
      best = std::move(left_out);
      best_kept = left_out_kept;
    }
    best.problems.push_back(collection_problem("fewer_instances_choice", Severity::Note,
                                               "meshes with fewer patches of a label than most: " + choice));
  }
  for (const std::string& note : notes) best.problems.push_back(collection_problem("missing_label_choice", Severity::Note, note));
  if (best.buildable()) {  // the kit's own invariants, as far as the collection can tell
    const std::string problem = kit_invariant_problem(predict_kit(best).kit);
    if (!problem.empty()) best.problems.push_back(collection_problem("kit_invariant", Severity::Error, problem));
  }
  return best;
}

}  // namespace icomp
