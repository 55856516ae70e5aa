// `icomp <command> ...`: dispatches to one function per command (inspect, example, build, assemble,
// plate, eval, dissim, subset). Exit codes: 0 success, 1 unusable input, 2 usage error.
#include <cstdio>
#include <cstring>
#include <string>

#include "commands.hpp"

namespace {

using namespace icomp_cli;

const Command commands[] = {
    {"inspect", "check a collection: meshes, slots, borders, slot graph and every problem", run_inspect, inspect_usage},
    {"example", "write the built-in example collection (smooth four-legged creatures)", run_example, example_usage},
    {"build", "build a kit of interchangeable, printable components from a collection", run_build, nullptr, build_usage},
    {"assemble", "place one component per slot of a kit and write the chimera", run_assemble, assemble_usage},
    {"plate", "a chimera's (or a kit's) parts turned to print and packed on beds, as one 3MF", run_plate, plate_usage},
    {"eval", "ARAP energy with and without contour optimization (the paper's Fig. 25)", run_eval, eval_usage},
    {"dissim", "one shard of the D_shape pair matrix of a collection (§7.4), for any machine", run_dissim, dissim_usage},
    {"subset", "the k most compatible meshes of a collection (§7.4), written as a manifest", run_subset, subset_usage},
};

void print_help() {
  std::printf(
      "icomp - interchangeable components for assembly-based modelling\n\n"
      "usage: icomp <command> [arguments]   (icomp <command> --help for details)\n\ncommands:\n");
  for (const auto& c : commands) std::printf("  %-10s %s\n", c.name, c.summary);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    print_help();
    return 2;
  }
  const std::string name = argv[1];
  if (name == "--help" || name == "-h" || name == "help") {
    print_help();
    return 0;
  }
  for (const auto& c : commands) {
    if (name != c.name) continue;
    Args args(argv + 2, argv + argc);
    if (wants_help(args)) {
      std::printf("%s", c.usage_text ? c.usage_text().c_str() : c.usage);
      return 0;
    }
    return c.run(args);
  }
  std::fprintf(stderr, "icomp: unknown command '%s'\n\n", name.c_str());
  print_help();
  return 2;
}
