// `icomp example <DIR> [--kind creatures|chairs] [--count N] [--seed S] [--format off|obj] [--messy] [--unknown-names]
// [--force]`: writes the built-in example collection (meshes, label files, collection.json) into DIR.
#include <sys/stat.h>

#include <cstdio>
#include <filesystem>
#include <system_error>
#include <cstdlib>
#include <string>
#include <vector>

#include "commands.hpp"
#include "icomp/collection/example_files.hpp"

namespace icomp_cli {

const char* const example_usage =
    "usage: icomp example <DIR> [--kind creatures|chairs] [--count N] [--seed S] [--format off|obj]\n"
    "                     [--messy] [--unknown-names] [--force]\n\n"
    "  writes N (default 6) smooth four-legged creatures with part labels (torso, head, neck, leg,\n"
    "  tail, ear) into DIR as <name>.off + <name>_labels.txt (or OBJ with one group per label) and a\n"
    "  collection.json manifest; the same seed gives the same creatures\n"
    "  --kind chairs  armchairs instead (seat, back, arm, leg), each arm touching seat and back, so\n"
    "                the slots form two cycles (§7.2)\n"
    "  --messy       as real collections are: creature 1 without its tail and with a strip of its\n"
    "                neck painted head (head and torso touch at one vertex), 2 without its neck and with\n"
    "                its tail tip pushed back through its tail, 3 with its ears labelled head and its\n"
    "                front legs painted as one patch, 4 with a surplus ear patch on its snout, every\n"
    "                creature turned, scaled and moved at random\n"
    "  --unknown-names  labels named corpus, caput, collum, crus, cauda, auris: words no frame hint\n"
    "                knows, so the frame comes from the shape\n"
    "                (--messy and --unknown-names: creatures only)\n"
    "  --force       overwrite existing files\n\n"
    "exit status: 0 written, 1 cannot write, 2 usage error\n";

namespace {

bool exists(const std::string& path) {
  struct stat st;
  return ::stat(path.c_str(), &st) == 0;
}

}  // namespace

int run_example(const Args& args) {
  std::string dir, format = "off";
  bool force = false;
  icomp::ExampleOptions options;
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    long long v = 0;
    if (a == "--force") force = true;
    else if (a == "--messy") options.messy = true;
    else if (a == "--unknown-names") options.unknown_names = true;
    else if ((a == "--count" || a == "--seed" || a == "--format" || a == "--kind") && i + 1 < args.size()) {
      const std::string& value = args[++i];
      if (a == "--kind") {
        if (value != "creatures" && value != "chairs") {
          std::fprintf(stderr, "icomp example: --kind must be creatures or chairs\n");
          return 2;
        }
        options.kind = value == "chairs" ? icomp::ExampleKind::Chairs : icomp::ExampleKind::Creatures;
      } else if (a == "--format") {
        if (value != "off" && value != "obj") {
          std::fprintf(stderr, "icomp example: --format must be off or obj\n");
          return 2;
        }
        format = value;
      } else if (a == "--count" && parse_int(value, 1, 100, v)) options.count = static_cast<int>(v);
      else if (a == "--seed" && parse_int(value, 0, (1ll << 62), v)) options.seed = static_cast<uint64_t>(v);
      else {
        std::fprintf(stderr, "icomp example: bad value '%s' for %s\n\n%s", value.c_str(), a.c_str(), example_usage);
        return 2;
      }
    } else if (!a.empty() && a[0] == '-') {
      std::fprintf(stderr, "icomp example: unknown or incomplete option '%s'\n\n%s", a.c_str(), example_usage);
      return 2;
    } else if (dir.empty()) dir = a;
    else {
      std::fprintf(stderr, "icomp example: more than one folder given\n\n%s", example_usage);
      return 2;
    }
  }
  if (dir.empty()) {
    std::fprintf(stderr, "icomp example: no folder given\n\n%s", example_usage);
    return 2;
  }
  if (options.kind != icomp::ExampleKind::Creatures && (options.messy || options.unknown_names)) {
    std::fprintf(stderr, "icomp example: --messy and --unknown-names are for the creatures only\n\n%s", example_usage);
    return 2;
  }
  icomp::Expected<icomp::FileSet> files = icomp::example_collection_files(options, format);
  if (!files) {
    std::fprintf(stderr, "icomp example: %s\n", files.error().message.c_str());
    return 1;
  }
  std::error_code created;
  std::filesystem::create_directories(dir, created);  // parents too: `icomp example out/creatures`
  if (created || !std::filesystem::is_directory(dir)) {
    std::fprintf(stderr, "icomp example: cannot create folder %s%s%s\n", dir.c_str(), created ? ": " : "",
                 created ? created.message().c_str() : "");
    return 1;
  }
  std::vector<std::string> existing;
  for (const auto& f : *files)
    if (exists(dir + "/" + f.path)) existing.push_back(f.path);
  if (!existing.empty() && !force) {
    std::fprintf(stderr, "icomp example: %s already holds %s%s; use --force to overwrite\n", dir.c_str(),
                 existing[0].c_str(), existing.size() > 1 ? (" and " + std::to_string(existing.size() - 1) + " more").c_str() : "");
    return 1;
  }
  for (const auto& f : *files) {
    const icomp::Status s = icomp::write_file(dir + "/" + f.path, f.bytes);
    if (!s) {
      std::fprintf(stderr, "icomp example: %s\n", s.error().message.c_str());
      return 1;
    }
  }
  std::printf("wrote %d %s and collection.json to %s\n", options.count, icomp::to_string(options.kind), dir.c_str());
  return 0;
}

}  // namespace icomp_cli
