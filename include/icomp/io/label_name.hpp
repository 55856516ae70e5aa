// What a label name may be. Label names come from label files, OBJ groups, glTF names and the
// manifest, and become slot names, keys of kit.json and (through safe_file_name) file names, so
// a name is refused when read if it would be unreadable there: empty, longer than 256 bytes, a
// control character (NUL, newline, escape, …) or bytes that are not UTF-8 (the input/output edge).
#pragma once

#include <cstdio>
#include <string>
#include <string_view>

namespace icomp {

inline constexpr size_t kMaxLabelNameBytes = 256;

// `name` for a message: control characters and stray bytes as \xNN, cut after `max` bytes.
inline std::string shown_name(std::string_view name, size_t max = 60) {
  std::string out;
  for (size_t i = 0; i < name.size(); ++i) {
    if (out.size() >= max) return out + "… (" + std::to_string(name.size()) + " bytes)";
    const unsigned char c = static_cast<unsigned char>(name[i]);
    if (c < 0x20 || c == 0x7f || c >= 0x80) {
      char hex[8];
      std::snprintf(hex, sizeof hex, "\\x%02x", c);
      out += hex;
    } else {
      out += static_cast<char>(c);
    }
  }
  return out;
}

// Why `name` cannot be a label name, or "" when it can.
inline std::string label_name_problem(std::string_view name) {
  if (name.empty()) return "a label name is empty";
  if (name.size() > kMaxLabelNameBytes)
    return "label name " + shown_name(name) + " is longer than " + std::to_string(kMaxLabelNameBytes) + " bytes";
  for (size_t i = 0; i < name.size();) {
    const unsigned char c = static_cast<unsigned char>(name[i]);
    if (c < 0x20 || c == 0x7f) return "label name \"" + shown_name(name) + "\" holds a control character";
    // One UTF-8 sequence: its length from the lead byte, continuation bytes 10xxxxxx, no overlong
    // two-byte forms (C0, C1) and nothing past U+10FFFF (F5 and up).
    const int length = c < 0x80 ? 1 : (c >= 0xc2 && c <= 0xdf) ? 2 : (c >= 0xe0 && c <= 0xef) ? 3 : (c >= 0xf0 && c <= 0xf4) ? 4 : 0;
    bool valid = length > 0 && i + length <= name.size();
    for (int k = 1; valid && k < length; ++k) valid = (static_cast<unsigned char>(name[i + k]) & 0xc0) == 0x80;
    if (!valid) return "label name \"" + shown_name(name) + "\" is not UTF-8 text";
    i += static_cast<size_t>(length);
  }
  return "";
}

}  // namespace icomp
