// `icomp inspect <collection> [--json]`: loads a collection (manifest or folder), builds it and
// prints meshes, slots, borders, the slot graph and every problem. Exit 0 when it can be built.
#include <cstdio>

#include "cli_support.hpp"
#include "commands.hpp"
#include "icomp/collection/collection_report.hpp"
#include "icomp/collection/load_collection.hpp"

namespace icomp_cli {

const char* const inspect_usage =
    "usage: icomp inspect <collection> [--json] [--allow-outside] [--max-input-mb N]\n\n"
    "  <collection>      a collection.json manifest, a folder holding one, or a folder of mesh files\n"
    "                    with sibling label files (<stem>_labels.txt or <stem>.seg)\n"
    "  --json            print one JSON object with keys meshes, slots, borders, graph, problems\n"
    ICOMP_CLI_ALLOW_OUTSIDE_USAGE ICOMP_CLI_MAX_INPUT_USAGE "\n"
    "exit status: 0 the collection can be built, 1 it cannot (every reason is listed), 2 usage error\n";

int run_inspect(const Args& args) {
  std::string path, error;
  bool json = false;
  icomp::CollectionReadOptions read;
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    if (parse_read_flag(args, i, true, read.allow_outside, read.max_file_bytes, error)) {
      if (!error.empty()) {
        std::fprintf(stderr, "icomp inspect: %s\n\n%s", error.c_str(), inspect_usage);
        return 2;
      }
    } else if (a == "--json") json = true;
    else if (!a.empty() && a[0] == '-') {
      std::fprintf(stderr, "icomp inspect: unknown option '%s'\n\n%s", a.c_str(), inspect_usage);
      return 2;
    } else if (path.empty()) path = a;
    else {
      std::fprintf(stderr, "icomp inspect: more than one collection given\n\n%s", inspect_usage);
      return 2;
    }
  }
  if (path.empty()) {
    std::fprintf(stderr, "icomp inspect: no collection given\n\n%s", inspect_usage);
    return 2;
  }
  icomp::Expected<icomp::Collection> c = icomp::load_collection(path, {}, read);
  if (!c) {
    std::fprintf(stderr, "icomp inspect: %s\n", c.error().message.c_str());
    return 1;
  }
  if (json) std::printf("%s\n", icomp::collection_report_json(*c).dump(2, ' ', false, nlohmann::json::error_handler_t::replace).c_str());
  else std::printf("%s", icomp::collection_report_text(*c).c_str());
  return c->buildable() ? 0 : 1;
}

}  // namespace icomp_cli
