// File names made from user text (mesh ids, slot names) and checks on paths read from a kit. A
// label is whatever a label file, an OBJ group or a manifest says, so it may hold '/', "..", NUL or
// bytes a file system treats specially: every name written is built here from a small character
// set, and every path a kit names is checked to stay inside the kit (the input/output edge).
#pragma once

#include <algorithm>
#include <cctype>
#include <map>
#include <string>
#include <string_view>
#include <vector>

namespace icomp {

// The characters a generated file name keeps; every other byte (UTF-8 sequences included)
// becomes '_'. Documented in docs/reliability.md.
inline bool is_safe_file_char(char c) {
  const unsigned char u = static_cast<unsigned char>(c);
  return (u < 128 && std::isalnum(u)) || c == '.' || c == '_' || c == '-';
}

// `text` as one file-name component: each byte outside the safe set becomes '_', a leading dot
// too (so never ".", ".." or a hidden file); at most `max_length` bytes, never empty.
inline std::string safe_file_name(std::string_view text, size_t max_length = 64) {
  std::string out;
  for (char c : text) {
    if (out.size() >= max_length) break;
    out += is_safe_file_char(c) && !(c == '.' && out.empty()) ? c : '_';
  }
  return out.empty() ? std::string("_") : out;
}

// Gives each wanted name a unique file name: the first keeps it, later ones get "-2", "-3", …
// Names are compared without case, since "Leg" and "leg" are one file on some file systems.
// Returns per wanted name the name to use; `renamed` lists "wanted -> used" for the report.
inline std::vector<std::string> unique_file_names(const std::vector<std::string>& wanted,
                                                  std::vector<std::string>* renamed = nullptr) {
  auto folded = [](const std::string& s) {
    std::string f = s;
    for (char& c : f) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    return f;
  };
  std::map<std::string, int> taken;
  for (const std::string& w : wanted) taken.emplace(folded(w), 0);
  std::map<std::string, int> used;
  std::vector<std::string> out;
  out.reserve(wanted.size());
  for (const std::string& w : wanted) {
    std::string name = w;
    if (used.count(folded(name)))
      for (int k = 2;; ++k) {
        name = w + "-" + std::to_string(k);
        if (!used.count(folded(name)) && !taken.count(folded(name))) break;
      }
    used.emplace(folded(name), 1);
    if (renamed && name != w) renamed->push_back(w + " -> " + name);
    out.push_back(name);
  }
  return out;
}

// True when `path` is relative, '/'-separated, and every component is a plain name (no empty
// component, ".", "..", backslash or NUL): a path that cannot leave the folder it is joined to.
inline bool is_contained_relative_path(std::string_view path) {
  if (path.empty() || path.front() == '/') return false;
  size_t start = 0;
  while (start <= path.size()) {
    const size_t end = std::min(path.find('/', start), path.size());
    const std::string_view part = path.substr(start, end - start);
    if (part.empty() || part == "." || part == "..") return false;
    for (char c : part)
      if (c == '\\' || c == '\0') return false;
    start = end + 1;
  }
  return true;
}

}  // namespace icomp
