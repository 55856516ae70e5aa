// BuildOptions from JSON, the form the CLI's flags, the wasm module and the page share:
//   {"contour_optimization": true, "c1_continuity": true, "alpha": 0.1, "lambda": 0.9, "print_height_mm": 80,
//    "contour_smoothness": 0.5, "contour_cut": true, "pose_weight": 0, "fold_rounds": 5,
//    "connector": {"size": 6, "depth": 4, "bevel": 0.5, "clearance": 0.15, "mouth_chamfer": 0.4,
//                  "min_wall": 1.2, "enabled": true},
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
#include "icomp/pipeline.hpp"

namespace icomp {

namespace options_json_detail {

inline Status known_keys(const nlohmann::json& j, const std::set<std::string>& keys, const std::string& where) {
  for (auto it = j.begin(); it != j.end(); ++it)
    if (!keys.count(it.key()))
      return make_error(ErrorCode::InvalidArgument, where + ": unknown option \"" + it.key() + "\"");
  return {};
}

inline Status read_number(const nlohmann::json& j, const char* key, double& out, const std::string& where) {
  if (!j.contains(key)) return {};
  if (!j[key].is_number())
    return make_error(ErrorCode::InvalidArgument, where + ": option \"" + key + "\" must be a number");
  out = j[key].get<double>();
  return {};
}

inline Status read_bool(const nlohmann::json& j, const char* key, bool& out, const std::string& where) {
  if (!j.contains(key)) return {};
  if (!j[key].is_boolean())
    return make_error(ErrorCode::InvalidArgument, where + ": option \"" + key + "\" must be true or false");
  out = j[key].get<bool>();
  return {};
}

}  // namespace options_json_detail

// Applies the options in `text` on top of `options`. `where` names the source in errors.
inline Status apply_build_options_json(const std::string& text, BuildOptions& options, const std::string& where) {
  using namespace options_json_detail;
  if (text.empty()) return {};
  const nlohmann::json j = nlohmann::json::parse(text, nullptr, false);
  if (j.is_discarded() || !j.is_object()) return make_error(ErrorCode::InvalidArgument, where + ": not a JSON object");
  ICOMP_TRY(known_keys(j, {"contour_optimization", "c1_continuity", "alpha", "lambda", "print_height_mm", "contour_smoothness", "contour_cut",
                         "pose_weight", "fold_rounds", "connector", "weights"}, where));
  ICOMP_TRY(read_bool(j, "contour_optimization", options.contour.optimize, where));
  ICOMP_TRY(read_bool(j, "c1_continuity", options.c1_continuity, where));
  ICOMP_TRY(read_number(j, "alpha", options.contour.alpha, where));
  ICOMP_TRY(read_number(j, "contour_smoothness", options.contour.smoothness, where));
  ICOMP_TRY(read_bool(j, "contour_cut", options.contour.cut_mesh, where));
  ICOMP_TRY(read_number(j, "lambda", options.common_loop.lambda, where));
  ICOMP_TRY(read_number(j, "pose_weight", options.refinement.arap.pose_weight, where));
  if (!(options.refinement.arap.pose_weight >= 0) || !std::isfinite(options.refinement.arap.pose_weight))
    return make_error(ErrorCode::InvalidArgument, where + ": \"pose_weight\" must be a number ≥ 0");
  if (j.contains("fold_rounds")) {
    const nlohmann::json& n = j["fold_rounds"];
    if (!n.is_number_integer() || n.get<long long>() < 0 || n.get<long long>() > 10)
      return make_error(ErrorCode::InvalidArgument, where + ": \"fold_rounds\" must be a whole number from 0 to 10");
    options.fold_rounds = n.get<int>();
  }
  ICOMP_TRY(read_number(j, "print_height_mm", options.print.print_height_mm, where));
  if (j.contains("connector")) {
    const nlohmann::json& c = j["connector"];
    const std::string cw = where + ": connector";
    if (!c.is_object()) return make_error(ErrorCode::InvalidArgument, cw + " must be an object");
    ICOMP_TRY(known_keys(c, {"size", "depth", "bevel", "clearance", "mouth_chamfer", "min_wall", "enabled"}, cw));
    ConnectorOptions& o = options.components.connector;
    ICOMP_TRY(read_number(c, "size", o.size, cw));
    ICOMP_TRY(read_number(c, "depth", o.depth, cw));
    ICOMP_TRY(read_number(c, "bevel", o.bevel, cw));
    ICOMP_TRY(read_number(c, "clearance", o.clearance, cw));
    ICOMP_TRY(read_number(c, "mouth_chamfer", o.mouth_chamfer, cw));
    ICOMP_TRY(read_number(c, "min_wall", o.min_wall, cw));
    ICOMP_TRY(read_bool(c, "enabled", options.components.add_connectors, cw));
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
