// The pair matrix of §7.4 as files: one JSON file per shard (what `icomp dissim --shard i/n`
// writes), read back and merged into the full D_shape matrix (what `icomp subset --dissim` uses).
// A shard names the collection it was computed from by a fingerprint (shape_dissimilarity.hpp), so
// shards of another collection or other §4 options are refused instead of mixed in. Numbers are
// written so they read back exactly: a merged matrix does not depend on how it was sharded.
#pragma once

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include <cmath>
#include <limits>
#include <map>
#include <string>
#include <string_view>
#include <vector>

#include "icomp/core/error.hpp"
#include "icomp/subset/shape_dissimilarity.hpp"

namespace icomp {

inline constexpr int kDissimilarityFormat = 1;

struct DissimilarityShard {
  std::string fingerprint;
  std::vector<std::string> meshes;   // mesh ids, collection order
  std::vector<std::string> borders;  // border names the values refer to
  int shard = 1, shards = 1;         // 1-based: shard `shard` of `shards`
  std::vector<PairDissimilarity> pairs;
};

struct DissimilarityMatrix {
  std::string fingerprint;
  std::vector<std::string> meshes;
  Eigen::MatrixXd d_shape;  // symmetric, zero diagonal; +infinity for meshes sharing no border
};

inline std::string dissimilarity_shard_file_name(int shard, int shards) {
  return "dissim-" + std::to_string(shard) + "-of-" + std::to_string(shards) + ".json";
}

namespace dissim_detail {

// JSON has no infinity: a pair sharing no border is null.
inline nlohmann::json number_or_null(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); }

inline Error bad(const std::string& file, const std::string& what) {
  return make_error(ErrorCode::InvalidArgument, file + ": " + what);
}

}  // namespace dissim_detail

inline std::string dissimilarity_shard_json(const DissimilarityShard& s) {
  using dissim_detail::number_or_null;
  nlohmann::json j = {{"icomp_dissim", kDissimilarityFormat}, {"fingerprint", s.fingerprint}, {"shard", s.shard},
                      {"shards", s.shards},  {"meshes", s.meshes},     {"borders", s.borders}};
  nlohmann::json pairs = nlohmann::json::array();
  for (const PairDissimilarity& p : s.pairs) {
    nlohmann::json borders = nlohmann::json::object();
    for (const BorderDissimilarity& b : p.borders) {
      borders[s.borders[b.border]] = number_or_null(b.value);
      if (b.flow_failed) borders[s.borders[b.border] + ":flow_failed"] = true;
    }
    pairs.push_back({{"a", s.meshes[p.a]}, {"b", s.meshes[p.b]}, {"d_shape", number_or_null(p.d_shape)}, {"borders", borders}});
  }
  j["pairs"] = pairs;
  return j.dump(1, ' ', false, nlohmann::json::error_handler_t::replace) + "\n";
}

// Reads a shard file's text (`file` names it in errors). Checks the structure, not the fingerprint.
// Every value's type is checked before it is read: the core is built without exceptions too.
inline Expected<DissimilarityShard> parse_dissimilarity_shard(std::string_view text, const std::string& file) {
  using dissim_detail::bad;
  const nlohmann::json j = nlohmann::json::parse(text, nullptr, false);
  if (j.is_discarded() || !j.is_object()) return bad(file, "not a JSON object");
  if (!j.contains("icomp_dissim") || j["icomp_dissim"] != kDissimilarityFormat)
    return bad(file, "not a shard of icomp's pair matrix (format " + std::to_string(kDissimilarityFormat) + ")");
  auto strings = [&](const char* key, std::vector<std::string>& out) -> Status {
    if (!j.contains(key) || !j[key].is_array()) return bad(file, std::string("\"") + key + "\" must be an array of strings");
    for (const nlohmann::json& v : j[key]) {
      if (!v.is_string()) return bad(file, std::string("\"") + key + "\" must be an array of strings");
      out.push_back(v.get<std::string>());
    }
    return {};
  };
  auto integer = [&](const char* key, int& out) -> Status {
    if (!j.contains(key) || !j[key].is_number_integer()) return bad(file, std::string("\"") + key + "\" must be an integer");
    out = j[key].get<int>();
    return {};
  };
  // A value: a number ≥ 0, or null for +infinity.
  auto value = [&](const nlohmann::json& v, double& out) {
    if (v.is_null()) { out = std::numeric_limits<double>::infinity(); return true; }
    if (!v.is_number()) return false;
    out = v.get<double>();
    return std::isfinite(out) && out >= 0;
  };
  DissimilarityShard s;
  if (!j.contains("fingerprint") || !j["fingerprint"].is_string()) return bad(file, "\"fingerprint\" must be a string");
  s.fingerprint = j["fingerprint"].get<std::string>();
  ICOMP_TRY(integer("shard", s.shard));
  ICOMP_TRY(integer("shards", s.shards));
  ICOMP_TRY(strings("meshes", s.meshes));
  ICOMP_TRY(strings("borders", s.borders));
  if (s.shards < 1 || s.shard < 1 || s.shard > s.shards)
    return bad(file, "shard " + std::to_string(s.shard) + " of " + std::to_string(s.shards) + " is not a shard");
  std::map<std::string, int> mesh_index, border_index;
  for (size_t m = 0; m < s.meshes.size(); ++m) mesh_index[s.meshes[m]] = static_cast<int>(m);
  for (size_t b = 0; b < s.borders.size(); ++b) border_index[s.borders[b]] = static_cast<int>(b);
  if (!j.contains("pairs") || !j["pairs"].is_array()) return bad(file, "\"pairs\" must be an array");
  for (const nlohmann::json& p : j["pairs"]) {
    if (!p.is_object() || !p.contains("a") || !p["a"].is_string() || !p.contains("b") || !p["b"].is_string() ||
        !p.contains("d_shape") || !p.contains("borders") || !p["borders"].is_object())
      return bad(file, "a pair must be an object with strings \"a\", \"b\", \"d_shape\" and an object \"borders\"");
    const std::string a = p["a"].get<std::string>(), b = p["b"].get<std::string>();
    if (!mesh_index.count(a) || !mesh_index.count(b) || a == b) return bad(file, "pair (" + a + ", " + b + ") names no two of its meshes");
    PairDissimilarity pair;
    pair.a = mesh_index[a];
    pair.b = mesh_index[b];
    if (!value(p["d_shape"], pair.d_shape)) return bad(file, "pair (" + a + ", " + b + "): d_shape must be a number ≥ 0 or null");
    const nlohmann::json& borders = p["borders"];
    for (auto it = borders.begin(); it != borders.end(); ++it) {
      const std::string& name = it.key();
      if (name.size() > 12 && name.compare(name.size() - 12, 12, ":flow_failed") == 0) continue;
      if (!border_index.count(name)) return bad(file, "pair (" + a + ", " + b + ") names border '" + name + "', which the shard does not list");
      BorderDissimilarity bd;
      bd.border = border_index[name];
      if (!value(it.value(), bd.value)) return bad(file, "pair (" + a + ", " + b + "), border '" + name + "': not a number ≥ 0");
      bd.flow_failed = borders.contains(name + ":flow_failed");
      pair.borders.push_back(bd);
    }
    s.pairs.push_back(std::move(pair));
  }
  return s;
}

// Merges shards (files[i] names shards[i] in messages) into the matrix of the collection with
// these mesh ids and this fingerprint. Refuses a shard of other input, two shards disagreeing on a
// pair, and names every missing pair with the shard of `expected_shards` that should hold it.
inline Expected<DissimilarityMatrix> merge_dissimilarity_shards(const std::vector<DissimilarityShard>& shards,
                                                                const std::vector<std::string>& files,
                                                                const std::vector<std::string>& meshes,
                                                                const std::string& fingerprint) {
  const int n = static_cast<int>(meshes.size());
  DissimilarityMatrix out;
  out.fingerprint = fingerprint;
  out.meshes = meshes;
  out.d_shape = Eigen::MatrixXd::Zero(n, n);
  Eigen::MatrixXi have = Eigen::MatrixXi::Zero(n, n);
  std::map<int, int> shard_counts;  // shards (n of "i of n") -> how many files had it
  for (size_t s = 0; s < shards.size(); ++s) {
    const DissimilarityShard& shard = shards[s];
    if (shard.fingerprint != fingerprint || shard.meshes != meshes)
      return make_error(ErrorCode::InvalidArgument, files[s] + ": computed from another collection or other §4 options (fingerprint " +
                                                        shard.fingerprint + ", this collection's is " + fingerprint + ")");
    ++shard_counts[shard.shards];
    for (const PairDissimilarity& p : shard.pairs) {
      const int a = std::min(p.a, p.b), b = std::max(p.a, p.b);
      if (have(a, b) && out.d_shape(a, b) != p.d_shape)
        return make_error(ErrorCode::InvalidArgument, files[s] + ": pair (" + meshes[a] + ", " + meshes[b] +
                                                          ") differs from another shard's value for it");
      have(a, b) = 1;
      out.d_shape(a, b) = out.d_shape(b, a) = p.d_shape;
    }
  }
  std::vector<std::string> missing;
  long long k = 0, count = 0;
  // The shard count most files name tells which shard a missing pair belongs to.
  int expected = 0;
  for (const auto& [count_n, files_n] : shard_counts)
    if (expected == 0 || files_n > shard_counts[expected]) expected = count_n;
  for (int a = 0; a < n; ++a)
    for (int b = a + 1; b < n; ++b, ++k)
      if (!have(a, b)) {
        ++count;
        if (missing.size() < 20)
          missing.push_back("(" + meshes[a] + ", " + meshes[b] + ")" +
                            (expected ? " of shard " + std::to_string(k % expected + 1) + "/" + std::to_string(expected) : std::string()));
      }
  if (count) {
    std::string list;
    for (const std::string& m : missing) list += (list.empty() ? "" : ", ") + m;
    if (count > static_cast<long long>(missing.size())) list += ", …";
    return make_error(ErrorCode::InvalidArgument, std::to_string(count) + " of " + std::to_string(k) + " pairs are in no shard: " + list);
  }
  return out;
}

// The matrix as JSON: {"meshes": [...], "d_shape": [[...], ...]} (null for +infinity).
inline nlohmann::json dissimilarity_matrix_json(const DissimilarityMatrix& m) {
  nlohmann::json rows = nlohmann::json::array();
  for (Eigen::Index a = 0; a < m.d_shape.rows(); ++a) {
    nlohmann::json row = nlohmann::json::array();
    for (Eigen::Index b = 0; b < m.d_shape.cols(); ++b) row.push_back(dissim_detail::number_or_null(m.d_shape(a, b)));
    rows.push_back(row);
  }
  return {{"fingerprint", m.fingerprint}, {"meshes", m.meshes}, {"d_shape", rows}};
}

}  // namespace icomp
