// The Collection (§3): labelled meshes aligned to one frame, the slots (semantic regions, one per
// label instance) that become components, and for every pair of adjacent slots each mesh's
// semantic border as an individual edge loop. Plain data; built by build_collection.hpp.
#pragma once

#include <Eigen/Core>
#include <string>
#include <utility>
#include <vector>

#include "icomp/core/mesh.hpp"

namespace icomp {

enum class Severity {
  Note,     // a decision the default policy took (a merge, an absorbed patch): the user may disagree
  Warning,  // something later stages handle but the user should know (a cycle, a left-out mesh)
  Error,    // the collection cannot be built
};

inline const char* to_string(Severity s) {
  switch (s) {
    case Severity::Note: return "note";
    case Severity::Warning: return "warning";
    case Severity::Error: return "error";
  }
  return "error";
}

// One finding, in plain words, for the collection's problems and the build's warnings alike.
// `mesh` is the mesh's name (empty when the finding concerns the whole collection); `border`,
// `slot` and `label` name what it concerns, `vertex` a vertex of that mesh (-1 when none). `kind`
// says what it is for code that acts on it ("no_meshes", "connector_reduced", …): code never reads
// the message.
struct Problem {
  Problem() = default;
  Problem(Severity s, std::string text, std::string mesh_name = {}, std::string border_name = {}, int vertex_id = -1)
      : severity(s), message(std::move(text)), mesh(std::move(mesh_name)), border(std::move(border_name)), vertex(vertex_id) {}
  Severity severity = Severity::Error;
  std::string message;
  std::string mesh;
  std::string border;
  int vertex = -1;
  std::string kind;
  std::string slot;
  std::string label;
};

// A finding of reading or preparing the collection (Collection::problems).
inline Problem collection_problem(std::string kind, Severity s, std::string message, std::string mesh = {}) {
  Problem p(s, std::move(message), std::move(mesh));
  p.kind = std::move(kind);
  return p;
}

// A build warning (BuildReport, BorderReport).
inline Problem build_warning(std::string kind, std::string message, std::string mesh = {}, std::string border = {},
                             std::string slot = {}) {
  Problem p(Severity::Warning, std::move(message), std::move(mesh), std::move(border));
  p.kind = std::move(kind);
  p.slot = std::move(slot);
  return p;
}

// A slot is one (label, instance): a semantic region every mesh (or, for an optional slot, some
// meshes) provides and that becomes an interchangeable component.
struct Slot {
  std::string name;       // "leg.front_left", or the label alone when it has one instance
  std::string label;      // "leg"
  std::string instance;   // "front_left", empty for a single-instance label
  bool optional = false;  // meshes may lack it
  std::vector<int> meshes;  // indices of the meshes that provide this slot (sorted)
};

// A semantic border between two adjacent slots, slot_a < slot_b.
struct Border {
  std::string name;  // "slot_a|slot_b"
  int slot_a = -1, slot_b = -1;
  // Per mesh (indexed like Collection::meshes): the border as an ordered, closed, simple vertex
  // loop, slot_a's faces on the LEFT of the loop direction seen from outside (the loop runs
  // counter-clockwise around slot_a). Empty when the mesh lacks this border or its border is not
  // a single simple loop (then a Problem says why).
  std::vector<std::vector<int>> loops;
  int arc_meshes = 0;  // meshes where the border is an open arc ending where a third slot meets both
  int num_loops() const {
    int n = 0;
    for (const auto& l : loops) n += l.empty() ? 0 : 1;
    return n;
  }
};

// Where a mesh's painted §7.3 vertex weights come from.
enum class VertexWeightSource {
  None,   // all 1
  File,   // one given value per vertex (a manifest's weight file)
  Rules,  // "label -> weight" rules on the final face labels
};

inline const char* to_string(VertexWeightSource s) {
  switch (s) {
    case VertexWeightSource::None: return "none";
    case VertexWeightSource::File: return "file";
    case VertexWeightSource::Rules: return "rules";
  }
  return "none";
}

// Per mesh facts the report prints.
struct MeshInfo {
  std::string source;      // file it came from (or the name given to build_collection)
  std::string id;          // unique in the collection: the kit's name for the mesh (mesh_ids)
  int genus = -1;          // -1 when the mesh is not a closed manifold
  bool closed_manifold = false;
  int self_crossings = 0;  // edges passing through a face they do not touch (spatial/self_intersection.hpp)
  double residual = 0;     // RMS alignment residual of its labelled-region centroids, in aligned units
  bool reference = false;  // the mesh the others were aligned to
  bool transform_given = false;  // the manifest fixed its transform instead of the fit
  VertexWeightSource vertex_weights = VertexWeightSource::None;
};

// The slot adjacency graph: a tree is the basic case (§3); cycles need §7.2.
struct SlotGraph {
  std::vector<std::vector<int>> adjacency;  // per slot, the neighbouring slots (sorted)
  int components = 0;
  std::vector<std::vector<int>> cycles;     // a cycle basis, each cycle as slot ids in order
  bool is_tree() const { return components == 1 && cycles.empty(); }
};

// What becomes of a label some meshes lack (CollectionOptions::missing_labels).
enum class MissingLabel { Merge, Optional, LeaveOut };

inline const char* to_string(MissingLabel p) {
  switch (p) {
    case MissingLabel::Merge: return "merge";
    case MissingLabel::Optional: return "optional";
    case MissingLabel::LeaveOut: return "leave_out";
  }
  return "merge";
}

struct MissingLabelDecision {
  std::string label;
  MissingLabel policy;
  std::vector<int> lacking;  // the meshes without it
};

struct Collection {
  std::string name;
  // Aligned copies of the input meshes: V transformed by `transforms`, F unchanged, labels
  // re-indexed into the collection-wide label list after merges and absorbed patches.
  std::vector<Mesh> meshes;
  std::vector<std::string> label_names;  // collection-wide labels (Mesh::label_names equals this)
  std::vector<Eigen::Matrix4d> transforms;  // per mesh: input coordinates -> aligned (similarity)
  std::vector<double> weights;               // per mesh w_m ∈ [0,1] of §5.2, default 1
  std::vector<Eigen::VectorXd> vertex_weights;  // per mesh #V painted §7.3 weights W_i > 0; empty = all 1
  std::vector<MeshInfo> info;
  std::vector<Slot> slots;
  std::vector<Eigen::VectorXi> face_slot;    // per mesh, #F slot ids, -1 = in no slot
  std::vector<Border> borders;               // sorted by (slot_a, slot_b)
  SlotGraph graph;
  std::vector<Problem> problems;             // every finding, in the order the stages met them
  std::vector<MissingLabelDecision> missing;  // per label some meshes lack, what was done
  int input_slots = 0;  // slots the input offers before any label is merged away (coverage's unit)

  bool buildable() const {
    for (const auto& p : problems)
      if (p.severity == Severity::Error) return false;
    return !meshes.empty();
  }
  // The kit's name for mesh m (MeshInfo::id, unique in the collection).
  const std::string& mesh_id(int m) const {
    const MeshInfo& i = info[static_cast<size_t>(m)];
    return i.id.empty() ? meshes[static_cast<size_t>(m)].name : i.id;
  }
  int slot_index(const std::string& slot_name) const {
    for (size_t s = 0; s < slots.size(); ++s)
      if (slots[s].name == slot_name) return static_cast<int>(s);
    return -1;
  }
  int border_index(const std::string& border_name) const {
    for (size_t b = 0; b < borders.size(); ++b)
      if (borders[b].name == border_name) return static_cast<int>(b);
    return -1;
  }
};

// The collection without mesh m (its parts, loops and facts), for a run that goes on without it.
inline Collection without_mesh(const Collection& c, int m) {
  Collection out = c;
  auto drop = [m](auto& per_mesh) {
    if (m < static_cast<int>(per_mesh.size())) per_mesh.erase(per_mesh.begin() + m);
  };
  drop(out.meshes);
  drop(out.transforms);
  drop(out.weights);
  drop(out.vertex_weights);
  drop(out.info);
  drop(out.face_slot);
  for (Border& b : out.borders) drop(b.loops);
  for (Slot& s : out.slots) {
    std::vector<int> kept;
    for (int n : s.meshes)
      if (n != m) kept.push_back(n > m ? n - 1 : n);
    s.meshes = kept;
  }
  return out;
}

// Mesh m no longer gives slot s (its faces keep the slot, so its neighbours are still cut there).
// Returns whether it gave it.
inline bool leave_out_of_slot(Collection& c, int m, int s) {
  std::vector<int>& meshes = c.slots[static_cast<size_t>(s)].meshes;
  const auto it = std::lower_bound(meshes.begin(), meshes.end(), m);
  if (it == meshes.end() || *it != m) return false;
  meshes.erase(it);
  return true;
}

// One Error listing every error-severity problem (for callers that only need pass/fail).
inline Status collection_status(const Collection& c) {
  std::string msg;
  int n = 0;
  for (const auto& p : c.problems)
    if (p.severity == Severity::Error) {
      msg += (n++ ? "\n" : "") + p.message;
    }
  if (c.meshes.empty() && n == 0) msg = "the collection has no meshes", n = 1;
  if (n == 0) return {};
  return make_error(ErrorCode::Collection, msg);
}

}  // namespace icomp
