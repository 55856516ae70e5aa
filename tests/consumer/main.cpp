// Uses the installed headers: builds a kit from two generated creatures and checks it, passing
// its connection frames to the consumer's own Eigen code (own_eigen_code.cpp).
#include <icomp/collection/build_collection.hpp>
#include <icomp/collection/example_creatures.hpp>
#include <icomp/pipeline.hpp>

#include <cstdio>

// icomp's own targets build Eigen without SIMD (so the CLI's kits match the browser's to the bit);
// a consumer's code keeps Eigen's defaults.
#ifdef EIGEN_DONT_VECTORIZE
#error "icomp::icomp imposed its own Eigen settings on a consumer"
#endif

Eigen::Matrix4d consumer_inverse_frame(const Eigen::Matrix4d& frame);

int main() {
  icomp::ExampleOptions example;
  example.count = 2;
  icomp::Expected<std::vector<icomp::Mesh>> meshes = icomp::example_creatures(example);
  if (!meshes) return std::printf("consumer: %s\n", meshes.error().message.c_str()), 1;
  icomp::Expected<icomp::Collection> collection = icomp::build_collection(*meshes, {});
  if (!collection) return std::printf("consumer: %s\n", collection.error().message.c_str()), 1;
  icomp::Expected<icomp::KitBuild> built = icomp::build_kit(*collection, {});
  if (!built) return std::printf("consumer: %s\n", built.error().message.c_str()), 1;
  int watertight = 0, frames = 0, rigid = 0;
  for (const icomp::ComponentReport& c : built->report.components) watertight += c.watertight ? 1 : 0;
  for (const icomp::KitComponent& c : built->kit.components)
    for (const icomp::KitConnection& connection : c.connections) {
      // A rigid frame times its inverse (computed by code that never saw icomp) is the identity.
      const Eigen::Matrix4d product = connection.frame * consumer_inverse_frame(connection.frame);
      rigid += (product - Eigen::Matrix4d::Identity()).norm() < 1e-9 ? 1 : 0;
      ++frames;
    }
  std::printf("consumer: %zu components (%d watertight), %d of their %d connection frames rigid\n",
              built->kit.components.size(), watertight, rigid, frames);
  const bool ok = built->kit.components.size() == 2 * built->kit.slots.size() &&
                  watertight == static_cast<int>(built->kit.components.size()) && frames > 0 && rigid == frames;
  return ok ? 0 : 1;
}
