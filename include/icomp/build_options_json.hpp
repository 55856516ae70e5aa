// BuildOptions from JSON, the form the CLI's flags, the wasm module and the page share:
//   {"contour_optimization": true, "c1_continuity": true, "alpha": 0.1, "lambda": 0.9, "print_height_mm": 80,
//    "contour_smoothness": 0.5, "contour_cut": true, "pose_weight": 0, "fold_rounds": 5,
//    "connector": {"kind": "auto", "size": 6, "depth": 4, "bevel": 0.5, "clearance": 0.15, "mouth_chamfer": 0.4,
//                  "min_wall": 1.2, "enabled": true, "peg_diameter": 4, "pin_length": 8, …,
//                  "borders": {"<border name>": "pin"}}, "fit_connectors": true, "threads": 1,
//    "weights": {"<mesh stem>": [one preservation weight per vertex, §7.3]}}
// Every key is optional; an unknown key or a value of the wrong type is an error naming it.
#pragma once

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <set>
#include <string>

#include "icomp/collection/vertex_weights.hpp"
#include "icomp/core/error.hpp"
#include "icomp/build_option_table.hpp"
#include "icomp/io/label_name.hpp"
#include "icomp/pipeline.hpp"

namespace icomp {

namespace options_json_detail {

inline Status known_keys(const nlohmann::json& j, const std::set<std::string>& keys, const std::string& where) {
  for (auto it = j.begin(); it != j.end(); ++it)
    if (!keys.count(it.key()))
      return make_error(ErrorCode::InvalidArgument, where + ": unknown option \"" + shown_name(it.key()) + "\"");
  return {};
}

}  // namespace options_json_detail

// Applies the options in `text` on top of `options`. `where` names the source in errors. The keys,
// kinds and ranges are the option table's (build_option_table.hpp), plus "weights".
inline Status apply_build_options_json(const std::string& text, BuildOptions& options, const std::string& where) {
  using namespace options_json_detail;
  if (text.empty()) return {};
  const nlohmann::json j = nlohmann::json::parse(text, nullptr, false);
  if (j.is_discarded() || !j.is_object()) return make_error(ErrorCode::InvalidArgument, where + ": not a JSON object");
  std::set<std::string> top{"weights"}, connector{"borders"};
  for (const BuildOptionSpec& spec : build_option_table()) {
    const std::string key = spec.key;
    if (key.rfind("connector.", 0) == 0) connector.insert(key.substr(10)), top.insert("connector");
    else top.insert(key);
  }
  ICOMP_TRY(known_keys(j, top, where));
  if (j.contains("connector")) {
    if (!j["connector"].is_object()) return make_error(ErrorCode::InvalidArgument, where + ": connector must be an object");
    ICOMP_TRY(known_keys(j["connector"], connector, where + ": connector"));
  }
  for (const BuildOptionSpec& spec : build_option_table()) {
    const std::string key = spec.key;
    const bool nested = key.rfind("connector.", 0) == 0;
    if (nested && !j.contains("connector")) continue;
    const nlohmann::json& parent = nested ? j["connector"] : j;
    const std::string name = nested ? key.substr(10) : key;
    if (!parent.is_object() || !parent.contains(name)) continue;
    const nlohmann::json& value = parent[name];
    if (spec.kind == OptionKind::Choice) {
      if (!value.is_string()) return make_error(ErrorCode::InvalidArgument, where + ": option \"" + key + "\" must be one of " + spec.choices);
      if (Status s = check_option_choice(spec, value.get<std::string>()); !s) return s.error().with_context(where);
      *spec.text(options) = value.get<std::string>();
      continue;
    }
    if (spec.kind == OptionKind::Switch) {
      if (!value.is_boolean()) return make_error(ErrorCode::InvalidArgument, where + ": option \"" + key + "\" must be true or false");
      *spec.boolean(options) = value.get<bool>();
      continue;
    }
    if (!value.is_number()) return make_error(ErrorCode::InvalidArgument, where + ": option \"" + key + "\" must be a number");
    if (Status s = set_option_number(spec, value.get<double>(), options); !s) return s.error().with_context(where);
  }
  if (j.contains("connector") && j["connector"].contains("borders")) {
    const nlohmann::json& borders = j["connector"]["borders"];
    const std::string bw = where + ": connector.borders";
    if (!borders.is_object()) return make_error(ErrorCode::InvalidArgument, bw + " must map border names to connector kinds");
    const BuildOptionSpec* kind = find_option_spec("connector.kind");
    for (auto it = borders.begin(); it != borders.end(); ++it) {
      const std::string who = bw + ": border \"" + shown_name(it.key()) + "\"";
      if (!it.value().is_string()) return make_error(ErrorCode::InvalidArgument, who + " must be one of " + kind->choices);
      if (Status s = check_option_choice(*kind, it.value().get<std::string>()); !s) return s.error().with_context(who);
      options.border_connectors[it.key()] = it.value().get<std::string>();
    }
  }
  if (j.contains("weights")) {
    const nlohmann::json& w = j["weights"];
    if (!w.is_object()) return make_error(ErrorCode::InvalidArgument, where + ": \"weights\" must map mesh names to arrays");
    for (auto it = w.begin(); it != w.end(); ++it) {
      const std::string ww = where + ": weights of mesh \"" + it.key() + "\"";
      if (!it.value().is_array()) return make_error(ErrorCode::InvalidArgument, ww + " must be an array of numbers");
      Eigen::VectorXd values(static_cast<Eigen::Index>(it.value().size()));
      for (size_t i = 0; i < it.value().size(); ++i) {
        const nlohmann::json& x = it.value()[i];
        if (!x.is_number() || !(x.get<double>() >= 0) || !std::isfinite(x.get<double>()))
          return make_error(ErrorCode::InvalidArgument, ww + ": entry " + std::to_string(i) + " must be a number ≥ 0");
        // 0 paints "free to distort"; ARAP needs every cell weight positive, so it becomes a floor.
        values(static_cast<Eigen::Index>(i)) = std::max(x.get<double>(), kMinimumVertexWeight);
      }
      options.vertex_weights[it.key()] = values;
    }
  }
  return {};
}

}  // namespace icomp
