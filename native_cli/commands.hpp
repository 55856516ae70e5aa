// The icomp command's subcommands. Each takes its arguments (after the command name) and returns
// the process exit code: 0 success, 1 the input cannot be used (reasons printed), 2 usage error.
#pragma once

#include <string>
#include <vector>

namespace icomp_cli {

using Args = std::vector<std::string>;

struct Command {
  const char* name;
  const char* summary;
  int (*run)(const Args& args);
  const char* usage;  // printed by `icomp <command> --help`
  std::string (*usage_text)() = nullptr;  // instead of `usage`, where it is made at run time
};

int run_inspect(const Args& args);
int run_example(const Args& args);
int run_build(const Args& args);
int run_assemble(const Args& args);
int run_eval(const Args& args);
int run_dissim(const Args& args);
int run_subset(const Args& args);
int run_plate(const Args& args);

extern const char* const inspect_usage;
extern const char* const example_usage;
std::string build_usage();  // its options' lines come from the option table
extern const char* const assemble_usage;
extern const char* const eval_usage;
extern const char* const dissim_usage;
extern const char* const subset_usage;
extern const char* const plate_usage;

// True when args ask for help.
inline bool wants_help(const Args& args) {
  for (const auto& a : args)
    if (a == "--help" || a == "-h") return true;
  return false;
}

}  // namespace icomp_cli
