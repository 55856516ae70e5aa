// What build_kit's stages hand from one to the next: the meshes as the stages after §4 see them.
// §4's cuts and the loop refinement add vertices and faces, so each mesh's faces, slots, topology,
// painted weights and border loops change together, and travel together.
#pragma once

#include <Eigen/Core>

#include <string>
#include <vector>

#include "icomp/build_types.hpp"
#include "icomp/collection/collection.hpp"
#include "icomp/core/error.hpp"
#include "icomp/core/topology.hpp"

namespace icomp {

struct StagedMeshes {
  std::vector<Mesh> meshes;
  std::vector<Eigen::VectorXi> face_slot;     // per mesh, #F slot ids (-1: in no slot)
  std::vector<Topology> topology;             // of `meshes`
  std::vector<Eigen::VectorXd> painted;       // per mesh, #V §7.3 weights (empty: all 1)
  std::vector<Border> borders;                // the borders the kit makes common, their loops on `meshes`
};

// The collection as the first stage takes it. A border without a single loop in any mesh (slots
// that touch in one mesh only, along an arc) has nothing to make common; it is left out, and the
// parts that meet there with it (a warning each). Painted §7.3 weights, one per vertex of the
// input mesh: those in the build options (painted on the page) replace the collection's (from
// its manifest) for their mesh.
inline Expected<StagedMeshes> staged_meshes(const Collection& collection, const BuildOptions& options,
                                            std::vector<Problem>& warnings) {
  StagedMeshes out;
  const int num_meshes = static_cast<int>(collection.meshes.size());
  for (const Border& b : collection.borders)
    if (b.num_loops() > 0) out.borders.push_back(b);
    else warnings.push_back(build_warning("border_left_out", "border '" + b.name + "' is a loop in no mesh; left out (the parts meeting there are too)", {}, b.name));
  out.face_slot = collection.face_slot;
  for (const Mesh& m : collection.meshes) out.topology.push_back(build_topology(m));
  out.meshes = collection.meshes;
  out.painted.resize(num_meshes);
  for (int m = 0; m < num_meshes; ++m) {
    const auto weights = options.vertex_weights.find(collection.mesh_id(m));
    const bool from_options = weights != options.vertex_weights.end();
    if (from_options) out.painted[m] = weights->second;
    else if (m < static_cast<int>(collection.vertex_weights.size())) out.painted[m] = collection.vertex_weights[m];
    if ((from_options || out.painted[m].size() != 0) && out.painted[m].size() != out.meshes[m].V.rows())
      return make_error(ErrorCode::InvalidArgument, out.meshes[m].name + ": " + std::to_string(out.painted[m].size()) +
                                                        " painted weights for " + std::to_string(out.meshes[m].V.rows()) + " vertices");
  }
  return out;
}

}  // namespace icomp
