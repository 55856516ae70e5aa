// `icomp example <DIR> [--count N] [--seed S] [--format off|obj] [--force]`: writes the built-in
// example collection (meshes, label files, collection.json) into DIR.
#include <sys/stat.h>

#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "commands.hpp"
#include "icomp/collection/example_creatures.hpp"
#include "icomp/collection/manifest.hpp"
#include "icomp/io/mesh_io.hpp"

namespace icomp_cli {

const char* const example_usage =
    "usage: icomp example <DIR> [--count N] [--seed S] [--format off|obj] [--force]\n\n"
    "  writes N (default 6) smooth four-legged creatures with part labels (torso, head, neck, leg,\n"
    "  tail, ear) into DIR as <name>.off + <name>_labels.txt (or OBJ with one group per label) and a\n"
    "  collection.json manifest; the same seed gives the same creatures\n"
    "  --force       overwrite existing files\n\n"
    "exit status: 0 written, 1 cannot write, 2 usage error\n";

namespace {

bool parse_int(const std::string& s, long long lo, long long hi, long long& out) {
  char* end = nullptr;
  const long long v = std::strtoll(s.c_str(), &end, 10);
  if (s.empty() || *end != '\0' || v < lo || v > hi) return false;
  out = v;
  return true;
}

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
    else if ((a == "--count" || a == "--seed" || a == "--format") && i + 1 < args.size()) {
      const std::string& value = args[++i];
      if (a == "--format") {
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
  icomp::Expected<std::vector<icomp::Mesh>> meshes = icomp::example_creatures(options);
  if (!meshes) {
    std::fprintf(stderr, "icomp example: %s\n", meshes.error().message.c_str());
    return 1;
  }
  icomp::Manifest manifest;
  manifest.options.name = "creatures";
  std::vector<std::string> files;
  for (const auto& m : *meshes) {
    icomp::ManifestMesh entry;
    entry.mesh = m.name + "." + format;
    if (format == "off") entry.labels = m.name + "_labels.txt";
    files.push_back(entry.mesh);
    if (!entry.labels.empty()) files.push_back(entry.labels);
    manifest.meshes.push_back(entry);
  }
  files.push_back("collection.json");
  if (!exists(dir) && ::mkdir(dir.c_str(), 0755) != 0) {
    std::fprintf(stderr, "icomp example: cannot create folder %s\n", dir.c_str());
    return 1;
  }
  std::vector<std::string> existing;
  for (const auto& f : files)
    if (exists(dir + "/" + f)) existing.push_back(f);
  if (!existing.empty() && !force) {
    std::fprintf(stderr, "icomp example: %s already holds %s%s; use --force to overwrite\n", dir.c_str(),
                 existing[0].c_str(), existing.size() > 1 ? (" and " + std::to_string(existing.size() - 1) + " more").c_str() : "");
    return 1;
  }
  for (size_t i = 0; i < meshes->size(); ++i) {
    const icomp::Mesh& m = (*meshes)[i];
    icomp::Status s = icomp::write_mesh(dir + "/" + manifest.meshes[i].mesh, m);
    if (s && !manifest.meshes[i].labels.empty()) s = icomp::write_labels(dir + "/" + manifest.meshes[i].labels, m);
    if (!s) {
      std::fprintf(stderr, "icomp example: %s\n", s.error().message.c_str());
      return 1;
    }
  }
  const icomp::Status s = icomp::write_file(dir + "/collection.json", icomp::manifest_json(manifest));
  if (!s) {
    std::fprintf(stderr, "icomp example: %s\n", s.error().message.c_str());
    return 1;
  }
  std::printf("wrote %zu creatures and collection.json to %s\n", meshes->size(), dir.c_str());
  return 0;
}

}  // namespace icomp_cli
