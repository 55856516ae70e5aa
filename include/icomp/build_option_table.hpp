// Every build option a user can set, in one table: its JSON key, its command-line flag, its kind,
// its allowed range and its help line. The CLI's parser and --help, the JSON reader
// (build_options_json.hpp, which the page uses too) and validate() all read this table, so an
// out-of-range value gets the same message wherever it came from.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "icomp/build_types.hpp"
#include "icomp/core/error.hpp"

namespace icomp {

enum class OptionKind {
  Number,   // a double in [min, max]
  Integer,  // a whole number in [min, max]
  Switch,   // a bool; the flag (no value) sets it to `flag_sets`
  Choice,   // one of the words in `choices` ("auto|prism|…")
};

struct BuildOptionSpec {
  const char* key;       // JSON key; "connector.size" is "size" inside "connector"
  const char* flag;      // command-line flag, or nullptr (JSON only)
  const char* metavar;   // the flag's value in --help ("A", "MM"); unused for a switch
  OptionKind kind;
  double min = 0, max = 0;  // allowed range, inclusive (numbers and integers)
  bool flag_sets = false;   // what a switch's flag sets the bool to
  const char* help;
  double* (*number)(BuildOptions&) = nullptr;
  int* (*integer)(BuildOptions&) = nullptr;
  bool* (*boolean)(BuildOptions&) = nullptr;
  std::string* (*text)(BuildOptions&) = nullptr;
  const char* choices = nullptr;
};

// The words a choice option takes, and whether `word` is one of them.
inline std::vector<std::string> option_choices(const BuildOptionSpec& spec) {
  std::vector<std::string> out;
  std::string word;
  for (const char* c = spec.choices; c && *c; ++c) {
    if (*c == '|') out.push_back(word), word.clear();
    else word += *c;
  }
  if (!word.empty()) out.push_back(word);
  return out;
}

// The table. Ranges: what the stages can work with (a connector of 0 mm cannot be placed), and
// bounds far beyond any sensible value that keep the arithmetic finite (1e300 would overflow).
inline const std::vector<BuildOptionSpec>& build_option_table() {
  using K = OptionKind;
  static const std::vector<BuildOptionSpec> table = {
      {"contour_optimization", "--no-contour-optimization", "", K::Switch, 0, 0, false,
       "keep the semantic borders as they are (skip §4)", nullptr, nullptr,
       [](BuildOptions& o) { return &o.contour.optimize; }},
      {"c1_continuity", "--no-c1", "", K::Switch, 0, 0, false, "skip §7.1 (normals matched across every seam)", nullptr,
       nullptr, [](BuildOptions& o) { return &o.c1_continuity; }},
      {"close_cycles", "--no-close-cycles", "", K::Switch, 0, 0, false,
       "build a slot graph with cycles as if it were a tree (skip §7.2; a pick may then not close)", nullptr, nullptr,
       [](BuildOptions& o) { return &o.close_cycles; }},
      {"alpha", "--alpha", "A", K::Number, 0, 100, false, "§4 normal weight α",
       [](BuildOptions& o) { return &o.contour.alpha; }},
      {"contour_smoothness", "--contour-smoothness", "B", K::Number, 0, 1e3, false,
       "§4 length term β keeping the contours smooth (0 = the paper's flow)",
       [](BuildOptions& o) { return &o.contour.smoothness; }},
      {"contour_neighbours", "--contour-neighbours", "K", K::Integer, 0, 1000, false,
       "§4 on a border of more meshes than --all-pairs-up-to: each contour against its K most alike (0 = every pair)",
       nullptr, [](BuildOptions& o) { return &o.contour.neighbours; }},
      {"all_pairs_up_to", "--all-pairs-up-to", "N", K::Integer, 1, 100000, false,
       "§4 compares every pair of a border's contours (the paper) up to N meshes",
       nullptr, [](BuildOptions& o) { return &o.contour.all_pairs_up_to; }},
      {"contour_cut", "--no-contour-cut", "", K::Switch, 0, 0, false,
       "§4 snaps the contours to mesh vertices instead of cutting the mesh along them", nullptr, nullptr,
       [](BuildOptions& o) { return &o.contour.cut_mesh; }},
      {"lambda", "--lambda", "L", K::Number, 0, 1, false, "§5.1 weight of E_def against E_reg",
       [](BuildOptions& o) { return &o.common_loop.lambda; }},
      {"pose_weight", "--pose-weight", "P", K::Number, 0, 1e3, false,
       "§5.2 cost of turning a part away from where it pointed (0: the paper's plain ARAP; try 0.03)",
       [](BuildOptions& o) { return &o.refinement.arap.pose_weight; }},
      {"fold_rounds", "--fold-rounds", "N", K::Integer, 0, 10, false,
       "when §5.2 folds a mesh through itself, solve again up to N times with pose weight on the parts that crossed "
       "(0 = off)",
       nullptr, [](BuildOptions& o) { return &o.fold_rounds; }},
      {"print_height_mm", "--print-height-mm", "H", K::Number, 1e-3, 1e5, false,
       "assembled height of the reference mesh in mm", [](BuildOptions& o) { return &o.print.print_height_mm; }},
      {"connector.enabled", "--no-connectors", "", K::Switch, 0, 0, false, "caps only", nullptr, nullptr,
       [](BuildOptions& o) { return &o.components.add_connectors; }},
      {"connector.kind", "--connector", "KIND", K::Choice, 0, 0, false,
       "per border: auto (the first of prism, peg, pin that fits with its walls), prism, peg (keyed round peg), pin "
       "(holes in both caps for a separate pin), magnet (pockets for disc magnets) or none; per border in JSON "
       "connector.borders",
       nullptr, nullptr, nullptr, [](BuildOptions& o) { return &o.connector_kind; }, "auto|prism|peg|pin|magnet|none"},
      {"connector.size", "--connector-size", "MM", K::Number, 1e-3, 1e4, false, "base of the triangular connector",
       [](BuildOptions& o) { return &o.components.connector.size; }},
      {"connector.depth", "--connector-depth", "MM", K::Number, 1e-3, 1e4, false, "prism height",
       [](BuildOptions& o) { return &o.components.connector.depth; }},
      {"connector.peg_diameter", "--peg-diameter", "MM", K::Number, 1e-3, 1e4, false, "diameter of the keyed round peg",
       [](BuildOptions& o) { return &o.components.connector.peg_diameter; }},
      {"connector.peg_flat", nullptr, "MM", K::Number, 1e-4, 1e4, false, "how deep the peg's key (its flat) cuts into its circle",
       [](BuildOptions& o) { return &o.components.connector.peg_flat; }},
      {"connector.peg_depth", nullptr, "MM", K::Number, 1e-3, 1e4, false, "peg height",
       [](BuildOptions& o) { return &o.components.connector.peg_depth; }},
      {"connector.pin_diameter", "--pin-diameter", "MM", K::Number, 1e-3, 1e4, false, "diameter of the separate pin (filament)",
       [](BuildOptions& o) { return &o.components.connector.pin_diameter; }},
      {"connector.pin_length", "--pin-length", "MM", K::Number, 1e-3, 1e4, false, "length of the pin to cut; each cap holds half",
       [](BuildOptions& o) { return &o.components.connector.pin_length; }},
      {"connector.magnet_diameter", "--magnet-diameter", "MM", K::Number, 1e-3, 1e4, false, "disc magnet diameter",
       [](BuildOptions& o) { return &o.components.connector.magnet_diameter; }},
      {"connector.magnet_thickness", "--magnet-thickness", "MM", K::Number, 1e-3, 1e4, false, "disc magnet thickness",
       [](BuildOptions& o) { return &o.components.connector.magnet_thickness; }},
      {"connector.bevel", nullptr, "MM", K::Number, 0, 1e4, false, "bevel of the prism's and the peg's top",
       [](BuildOptions& o) { return &o.components.connector.bevel; }},
      {"connector.clearance", "--clearance", "MM", K::Number, -1e3, 1e3, false,
       "fit clearance, > 0 slip fit, < 0 press fit", [](BuildOptions& o) { return &o.components.connector.clearance; }},
      {"connector.mouth_chamfer", nullptr, "MM", K::Number, 0, 1e4, false, "chamfer of the socket's mouth",
       [](BuildOptions& o) { return &o.components.connector.mouth_chamfer; }},
      {"connector.min_wall", "--min-wall", "MM", K::Number, 0, 1e4, false, "material kept around a connector",
       [](BuildOptions& o) { return &o.components.connector.min_wall; }},
      {"fit_connectors", "--strict-connectors", "", K::Switch, 0, 0, false,
       "a connector that does not fit its cap is an error (default: it is shrunk, down to 2 mm, and dropped below "
       "that, with a warning)",
       nullptr, nullptr, [](BuildOptions& o) { return &o.fit_connectors; }},
      {"stability_samples", "--stability-samples", "N", K::Integer, 0, 100000, false,
       "random picks whose stability estimates the share of combinations that stand (0: none)", nullptr,
       [](BuildOptions& o) { return &o.stability_samples; }},
      {"sibling_interference", "--no-sibling-table", "", K::Switch, 0, 0, false,
       "skip measuring every sibling pair of components and the share of combinations where siblings pass through each other",
       nullptr, nullptr, [](BuildOptions& o) { return &o.sibling_interference; }},
      {"sibling_exact_up_to", "--sibling-exact-up-to", "N", K::Integer, 0, 100000000, false,
       "measure every sibling component triple and count the share exactly up to this many triples; past it, estimate the "
       "share from --sibling-samples random picks",
       nullptr, [](BuildOptions& o) { return &o.sibling_exact_up_to; }},
      {"sibling_samples", "--sibling-samples", "N", K::Integer, 1, 1000000, false,
       "random picks whose sibling triples estimate the share where the kit has more triples than --sibling-exact-up-to",
       nullptr, [](BuildOptions& o) { return &o.sibling_samples; }},
      {"threads", "--threads", "N", K::Integer, 1, 256, false,
       "worker threads: borders in §4, meshes in §5.2 (same bytes for any N)", nullptr,
       [](BuildOptions& o) { return &o.threads; }},
  };
  return table;
}

// The table's entry for `key`, or nullptr.
inline const BuildOptionSpec* find_option_spec(const std::string& key) {
  for (const BuildOptionSpec& spec : build_option_table())
    if (key == spec.key) return &spec;
  return nullptr;
}

// "alpha (--alpha)" or "connector.bevel": how messages name an option.
inline std::string option_name(const BuildOptionSpec& spec) {
  return spec.flag ? std::string(spec.key) + " (" + spec.flag + ")" : std::string(spec.key);
}

inline std::string format_option_number(double v) {
  char text[32];
  // A whole number in full (1e+08 would not read as the integer option it bounds); others shortest.
  if (std::isfinite(v) && std::abs(v) < 1e15 && v == std::floor(v)) std::snprintf(text, sizeof text, "%.0f", v);
  else std::snprintf(text, sizeof text, "%g", v);
  return text;
}

// The option's current value in `options` as text ("0.1", "5", "true").
inline std::string option_value_text(const BuildOptionSpec& spec, const BuildOptions& options) {
  BuildOptions& o = const_cast<BuildOptions&>(options);  // the accessors only read here
  switch (spec.kind) {
    case OptionKind::Number: return format_option_number(*spec.number(o));
    case OptionKind::Integer: return std::to_string(*spec.integer(o));
    case OptionKind::Switch: return *spec.boolean(o) ? "true" : "false";
    case OptionKind::Choice: return *spec.text(o);
  }
  return "";
}

// The message for a value outside the option's range (or not finite, or not whole).
inline Error option_range_error(const BuildOptionSpec& spec, double value) {
  const std::string range = spec.kind == OptionKind::Integer ? "a whole number from " : "a number from ";
  return make_error(ErrorCode::InvalidArgument, option_name(spec) + " must be " + range + format_option_number(spec.min) +
                                                    " to " + format_option_number(spec.max) + "; got " +
                                                    format_option_number(value));
}

inline Status check_option_choice(const BuildOptionSpec& spec, const std::string& value) {
  const std::vector<std::string> words = option_choices(spec);
  if (std::find(words.begin(), words.end(), value) != words.end()) return {};
  return make_error(ErrorCode::InvalidArgument, option_name(spec) + " must be one of " + spec.choices + "; got \"" + value + "\"");
}

inline Status check_option_number(const BuildOptionSpec& spec, double value) {
  const bool whole = spec.kind != OptionKind::Integer || value == std::floor(value);
  if (!std::isfinite(value) || value < spec.min || value > spec.max || !whole) return option_range_error(spec, value);
  return {};
}

// Sets a number or integer option, checking its range.
inline Status set_option_number(const BuildOptionSpec& spec, double value, BuildOptions& options) {
  ICOMP_TRY(check_option_number(spec, value));
  if (spec.kind == OptionKind::Number) *spec.number(options) = value;
  else *spec.integer(options) = static_cast<int>(value);
  return {};
}

// Every option of the table within its range: what build_kit checks before it starts, so options
// set in code (the library, the page) are held to the same rules as the CLI's and JSON's.
inline Status validate(const BuildOptions& options) {
  BuildOptions& o = const_cast<BuildOptions&>(options);  // the accessors only read here
  for (const BuildOptionSpec& spec : build_option_table()) {
    if (spec.kind == OptionKind::Switch) continue;
    if (spec.kind == OptionKind::Choice) {
      ICOMP_TRY(check_option_choice(spec, *spec.text(o)));
      continue;
    }
    ICOMP_TRY(check_option_number(spec, spec.kind == OptionKind::Number ? *spec.number(o) : static_cast<double>(*spec.integer(o))));
  }
  for (const auto& [border, kind] : options.border_connectors)
    if (Status s = check_option_choice(*find_option_spec("connector.kind"), kind); !s)
      return make_error(ErrorCode::InvalidArgument, "connector.borders: border \"" + border + "\": " + s.error().message);
  for (const auto& [mesh, weights] : options.vertex_weights)
    for (Eigen::Index i = 0; i < weights.size(); ++i)
      if (!std::isfinite(weights(i)) || weights(i) < 0)
        return make_error(ErrorCode::InvalidArgument, "weights of mesh \"" + mesh + "\": entry " + std::to_string(i) +
                                                          " must be a number ≥ 0");
  return {};
}

// The table as --help lines ("  --alpha A    §4 normal weight α (default 0.1)").
inline std::string option_help_lines(int width = 31) {
  const BuildOptions defaults;
  std::string out;
  for (const BuildOptionSpec& spec : build_option_table()) {
    if (!spec.flag) continue;
    std::string left = std::string("  ") + spec.flag + (spec.kind == OptionKind::Switch ? "" : std::string(" ") + spec.metavar);
    if (static_cast<int>(left.size()) < width) left.resize(static_cast<size_t>(width), ' ');
    else left += "  ";
    out += left + spec.help;
    if (spec.kind == OptionKind::Choice) out += " (" + std::string(spec.choices) + "; default " + option_value_text(spec, defaults) + ")";
    else if (spec.kind != OptionKind::Switch) out += " (default " + option_value_text(spec, defaults) + ")";
    out += "\n";
  }
  return out;
}

// The table as markdown, the reference in docs/cli.md.
inline std::string option_table_markdown() {
  const BuildOptions defaults;
  std::string out = "| flag | JSON key | default | allowed | what it does |\n|---|---|---|---|---|\n";
  for (const BuildOptionSpec& spec : build_option_table()) {
    std::string allowed = spec.kind == OptionKind::Switch   ? std::string("flag sets ") + (spec.flag_sets ? "true" : "false")
                          : spec.kind == OptionKind::Choice ? std::string(spec.choices)
                              : format_option_number(spec.min) + " … " + format_option_number(spec.max) +
                                    (spec.kind == OptionKind::Integer ? ", whole" : "");
    out += std::string("| ") + (spec.flag ? std::string("`") + spec.flag + (spec.kind == OptionKind::Switch ? "" : std::string(" ") + spec.metavar) + "`" : "—") +
           " | `" + spec.key + "` | " + option_value_text(spec, defaults) + " | " + allowed + " | " + spec.help + " |\n";
  }
  return out;
}

}  // namespace icomp
