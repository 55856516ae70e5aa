// A set of named files in memory: what the wasm module receives and returns, and what the CLI
// writes to a folder (the input/output edge).
#pragma once

#include <string>
#include <vector>

namespace icomp {

struct FileEntry {
  std::string path;   // relative, '/'-separated
  std::string bytes;
};

using FileSet = std::vector<FileEntry>;

}  // namespace icomp
