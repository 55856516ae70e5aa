// libFuzzer target for every mesh and label reader: any input must give a mesh that passes
// validate_mesh or an error, never a crash, a hang or an allocation the input does not pay for.
// Build: clang++ -std=c++17 -g -O1 -fsanitize=fuzzer,address,undefined -I include -I /usr/include/eigen3
//          tests/fuzz/fuzz_readers.cpp -o fuzz_readers && ./fuzz_readers -max_len=65536 -rss_limit_mb=1024
#define ICOMP_GLTF_IMPLEMENTATION
#include "icomp/io/mesh_io.hpp"

#include <cstdint>
#include <cstdlib>
#include <string_view>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view bytes(reinterpret_cast<const char*>(data), size);
  for (const char* name : {"f.off", "f.obj", "f.ply", "f.stl", "f.glb", "f.gltf"}) {
    auto mesh = icomp::read_mesh_bytes(bytes, name);
    if (!mesh) continue;
    if (!icomp::validate_mesh(*mesh)) std::abort();
    for (const char* labels : {"f_labels.txt", "f.seg"}) {
      icomp::Mesh copy = *mesh;
      if (icomp::read_labels_bytes(bytes, labels, copy) && !icomp::validate_mesh(copy)) std::abort();
    }
  }
  // Label files against a fixed mesh, so label parsing is reached without a valid mesh in the input.
  icomp::Mesh mesh;
  mesh.V = Eigen::MatrixXd::Zero(3, 3);
  mesh.F = Eigen::MatrixXi::Zero(16, 3);
  mesh.F.col(1).setOnes();
  mesh.F.col(2).setConstant(2);
  for (const char* labels : {"f_labels.txt", "f.seg"}) {
    icomp::Mesh copy = mesh;
    if (icomp::read_labels_bytes(bytes, labels, copy) && !icomp::validate_mesh(copy)) std::abort();
  }
  return 0;
}
