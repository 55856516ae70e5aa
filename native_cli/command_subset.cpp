// §7.4 on the command line:
//   `icomp dissim <collection> --shard I/N --out DIR`   shard I of N of the D_shape pair matrix,
//                                                        DIR/dissim-I-of-N.json (any host, any order)
//   `icomp subset <collection> -k K [--dissim DIR]`     the k most compatible meshes (branch and
//                                                        bound), from the merged shards or computed
//                                                        here, written as a manifest of them
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <set>
#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "cli_support.hpp"
#include "commands.hpp"
#include "icomp/collection/load_collection.hpp"
#include "icomp/io/file.hpp"
#include "icomp/subset/compatible_subset.hpp"
#include "icomp/subset/dissimilarity_json.hpp"
#include "icomp/subset/shape_dissimilarity.hpp"
#include "icomp/subset/shape_diversity.hpp"
#include "output_folder.hpp"

namespace icomp_cli {

const char* const dissim_usage =
    "usage: icomp dissim <collection> --shard I/N --out DIR [--threads N] [--force]\n"
    "                    [--allow-outside] [--max-input-mb N]\n\n"
    "  <collection>      as for icomp inspect\n"
    "  --shard I/N       compute shard I (1..N) of N of the pair list: every N-th pair from the I-th\n"
    "  --out DIR         write DIR/dissim-I-of-N.json (DIR is made when absent; nothing else in it is\n"
    "                    touched). When that file holds this shard of this collection already, nothing\n"
    "                    is computed: rerunning every shard after a failure reruns only the missing ones\n"
    "  --threads N       pairs computed concurrently (default 1; same bytes for any N)\n"
    "  --force           recompute and replace DIR/dissim-I-of-N.json whatever it holds\n" ICOMP_CLI_ALLOW_OUTSIDE_USAGE
        ICOMP_CLI_MAX_INPUT_USAGE "\n"
    "D_shape (§7.4) of two meshes: the mean over the borders both have of the §4 minimum of\n"
    "D(c_p, c_q) + D(c_q, c_p) + 2λ for the pair alone (0 for equal loops). Merge with icomp subset --dissim.\n"
    "exit status: 0 shard written (or already there), 1 the collection or the file cannot be used, 2 usage error\n";

const char* const subset_usage =
    "usage: icomp subset <collection> -k K [--dissim DIR] [--diversity MU] [--json] [--out FILE]\n"
    "                    [--force] [--threads N] [--allow-outside] [--max-input-mb N]\n\n"
    "  -k K              how many meshes the subset holds (1..number of meshes)\n"
    "  --dissim DIR      take D_shape from the shards icomp dissim wrote there (any shard counts, all\n"
    "                    pairs needed); without it every pair is computed here\n"
    "  --diversity MU    minimize max D_shape − MU · min G, G the D2 shape-distribution distance of two\n"
    "                    meshes (0..1): among equally compatible subsets prefer varied ones (default 0)\n"
    "  --json            print one JSON object: subset, score, matrix, nodes, optimal, manifest\n"
    "  --out FILE        the subset's manifest (default: subset-K.json beside the collection's meshes)\n"
    "  --force           replace FILE when it exists\n"
    "  --threads N       pairs computed concurrently (default 1)\n" ICOMP_CLI_ALLOW_OUTSIDE_USAGE ICOMP_CLI_MAX_INPUT_USAGE "\n"
    "exit status: 0 subset found and its manifest written, 1 the collection, the shards or the file\n"
    "cannot be used (missing pairs are named), 2 usage error\n";

namespace {

namespace fs = std::filesystem;

// The options both commands read.
struct SubsetArgs {
  std::string collection;
  icomp::CollectionReadOptions read;
  int threads = 1;
  bool force = false;
};

int load(const char* command, const SubsetArgs& a, icomp::Expected<icomp::Collection>& collection, const icomp::Progress& progress) {
  collection = icomp::load_collection(a.collection, progress, a.read);
  if (!collection) {
    end_progress_line();
    std::fprintf(stderr, "icomp %s: %s\n", command, collection.error().message.c_str());
    return 1;
  }
  if (icomp::Status s = icomp::collection_status(*collection); !s) {
    end_progress_line();
    std::fprintf(stderr, "icomp %s: %s cannot be built:\n%s\n", command, a.collection.c_str(), s.error().message.c_str());
    return 1;
  }
  return 0;
}

std::vector<std::string> mesh_ids(const icomp::Collection& c) {
  std::vector<std::string> ids;
  for (int m = 0; m < static_cast<int>(c.meshes.size()); ++m) ids.push_back(c.mesh_id(m));
  return ids;
}

std::vector<std::string> border_names(const icomp::DissimilaritySetup& setup) {
  std::vector<std::string> names;
  for (const icomp::Border& b : setup.staged.borders) names.push_back(b.name);
  return names;
}

// The manifest file the collection was read from ("" for a plain folder of meshes).
std::string manifest_of(const std::string& collection) {
  std::error_code ec;
  if (fs::is_directory(collection, ec)) {
    const fs::path m = fs::path(collection) / "collection.json";
    return fs::is_regular_file(m, ec) ? m.string() : std::string();
  }
  return collection;
}

// The subset's manifest text: the collection's own manifest with only the chosen meshes (every
// other key kept; a reference mesh left out is dropped), or for a plain folder a list of the
// chosen mesh files. Paths are relative to `target`'s folder.
icomp::Expected<std::string> subset_manifest(const icomp::Collection& c, const std::string& collection_path,
                                             const std::vector<int>& members, const fs::path& target, int k, bool& leads_out) {
  // The error-code forms throughout: this code is built without exceptions too.
  std::error_code ec;
  auto absolute = [&ec](const fs::path& p) {
    const fs::path a = fs::absolute(p, ec);
    return ec ? p : a;
  };
  auto canonical = [&](const fs::path& p) {
    const fs::path c = fs::weakly_canonical(absolute(p), ec);
    return (ec ? absolute(p) : c).string();
  };
  const fs::path target_dir = absolute(target).parent_path();
  // A path leading out of the manifest's folder is read only with --allow-outside (#38).
  leads_out = false;
  auto relative = [&](const std::string& source) {
    const fs::path r = fs::relative(absolute(source), target_dir, ec);
    const std::string path = ec || r.empty() ? absolute(source).string() : r.generic_string();
    leads_out |= path.rfind("..", 0) == 0 || fs::path(path).is_absolute();
    return path;
  };
  std::vector<std::string> chosen;
  for (int m : members) chosen.push_back(canonical(c.info[m].source));
  auto is_chosen = [&](const fs::path& p) { return std::find(chosen.begin(), chosen.end(), canonical(p)) != chosen.end(); };
  nlohmann::json out;
  const std::string manifest = manifest_of(collection_path);
  if (manifest.empty()) {
    out = {{"version", 1}, {"name", c.name + "-subset-" + std::to_string(k)}, {"meshes", nlohmann::json::array()}};
    for (int m : members) out["meshes"].push_back(relative(c.info[m].source));
    return out.dump(2) + "\n";
  }
  ICOMP_TRY_ASSIGN(const std::string text, icomp::read_file(manifest));
  out = nlohmann::json::parse(text, nullptr, false);
  if (out.is_discarded() || !out.is_object() || !out.contains("meshes") || !out["meshes"].is_array())
    return icomp::make_error(icomp::ErrorCode::InvalidArgument, manifest + ": not the manifest this collection was read from");
  const fs::path dir = fs::path(manifest).parent_path();
  nlohmann::json kept = nlohmann::json::array();
  std::string reference_kept;
  for (nlohmann::json entry : out["meshes"]) {
    const std::string mesh = entry.is_string() ? entry.get<std::string>() : entry.value("mesh", std::string());
    if (!is_chosen(dir / mesh)) continue;
    auto rebase = [&](const char* key) {
      if (entry.is_object() && entry.contains(key) && entry[key].is_string()) entry[key] = relative((dir / entry[key].get<std::string>()).string());
    };
    if (entry.is_string()) entry = relative((dir / mesh).string());
    rebase("mesh");
    rebase("labels");
    rebase("vertex_weights");
    kept.push_back(entry);
    if (out.contains("options") && out["options"].is_object() && out["options"].value("reference", std::string()) == mesh)
      reference_kept = mesh;
  }
  out["meshes"] = kept;
  if (out.contains("options") && out["options"].is_object() && out["options"].contains("reference")) {
    if (reference_kept.empty()) out["options"].erase("reference");
    else out["options"]["reference"] = relative((dir / reference_kept).string());
  }
  out["name"] = out.value("name", c.name) + "-subset-" + std::to_string(k);
  return out.dump(2) + "\n";
}

// Every dissim-*-of-*.json in dir, parsed.
int read_shards(const std::string& dir, const icomp::CollectionReadOptions& read, std::vector<icomp::DissimilarityShard>& shards,
                std::vector<std::string>& files) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) {
    std::fprintf(stderr, "icomp subset: %s: not a folder (--dissim names the folder icomp dissim --out wrote)\n", dir.c_str());
    return 1;
  }
  std::vector<std::string> names;
  for (const fs::directory_entry& e : fs::directory_iterator(dir, ec)) {
    const std::string name = e.path().filename().string();
    if (name.rfind("dissim-", 0) == 0 && name.size() > 5 && name.compare(name.size() - 5, 5, ".json") == 0 &&
        name.find("-of-") != std::string::npos && e.is_regular_file(ec))
      names.push_back(name);
  }
  std::sort(names.begin(), names.end());
  if (names.empty()) {
    std::fprintf(stderr, "icomp subset: %s holds no dissim-I-of-N.json shard (icomp dissim --shard I/N --out %s writes them)\n",
                 dir.c_str(), dir.c_str());
    return 1;
  }
  for (const std::string& name : names) {
    const std::string path = (fs::path(dir) / name).string();
    icomp::Expected<std::string> text = icomp::read_file(path, read.max_file_bytes);
    icomp::Expected<icomp::DissimilarityShard> shard =
        text ? icomp::parse_dissimilarity_shard(*text, path) : icomp::Expected<icomp::DissimilarityShard>(text.error());
    if (!shard) {
      std::fprintf(stderr, "icomp subset: %s\n", shard.error().message.c_str());
      return 1;
    }
    shards.push_back(std::move(*shard));
    files.push_back(path);
  }
  return 0;
}

// Parses what both commands share; other flags go to `rest`, each with the argument after it
// unless it is one of `switches`. Returns a usage error's text or "".
std::string parse_common(const Args& args, const std::set<std::string>& switches, SubsetArgs& a, std::vector<std::string>& rest) {
  std::string error;
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string& s = args[i];
    if (parse_read_flag(args, i, true, a.read.allow_outside, a.read.max_file_bytes, error)) {
      if (!error.empty()) return error;
    } else if (s == "--threads") {
      long long t = 0;
      if (i + 1 >= args.size() || !parse_int(args[i + 1], 1, 256, t)) return "--threads needs a whole number in 1..256";
      a.threads = static_cast<int>(t);
      ++i;
    } else if (s == "--force") a.force = true;
    else if (!s.empty() && s[0] == '-') {
      rest.push_back(s);
      // The value of a flag this parser does not know goes along with it.
      if (!switches.count(s) && i + 1 < args.size()) rest.push_back(args[++i]);
    } else if (a.collection.empty()) a.collection = s;
    else return "more than one collection given";
  }
  if (a.collection.empty()) return "no collection given";
  return "";
}

}  // namespace

int run_dissim(const Args& args) {
  SubsetArgs a;
  std::vector<std::string> rest;
  auto usage_error = [](const std::string& message) {
    std::fprintf(stderr, "icomp dissim: %s\n\n%s", message.c_str(), dissim_usage);
    return 2;
  };
  if (std::string e = parse_common(args, {}, a, rest); !e.empty()) return usage_error(e);
  long long shard = 0, shards = 0;
  std::string out;
  for (size_t i = 0; i < rest.size(); ++i) {
    const bool has_value = i + 1 < rest.size();
    if (rest[i] == "--shard" && has_value) {
      const std::string v = rest[++i];
      const size_t slash = v.find('/');
      if (slash == std::string::npos || !parse_int(v.substr(slash + 1), 1, 1000000, shards) ||
          !parse_int(v.substr(0, slash), 1, shards, shard))
        return usage_error("--shard needs I/N with 1 ≤ I ≤ N ≤ 1000000, such as 3/7");
    } else if (rest[i] == "--out" && has_value) out = rest[++i];
    else return usage_error("unknown or incomplete option '" + rest[i] + "'");
  }
  if (shards == 0) return usage_error("no --shard I/N given");
  if (out.empty()) return usage_error("no --out folder given");
  std::error_code ec;
  if (fs::exists(out, ec) && !fs::is_directory(out, ec)) {
    std::fprintf(stderr, "icomp dissim: %s: is not a folder\n", out.c_str());
    return 1;
  }
  const std::string file = (fs::path(out) / icomp::dissimilarity_shard_file_name(static_cast<int>(shard), static_cast<int>(shards))).string();
  const icomp::Progress progress = stderr_progress("icomp dissim");
  icomp::Expected<icomp::Collection> collection = icomp::make_error(icomp::ErrorCode::Cancelled, "not loaded");
  if (int rc = load("dissim", a, collection, progress)) return rc;
  icomp::BuildOptions options;
  options.threads = a.threads;
  const std::string fingerprint = icomp::dissimilarity_fingerprint(*collection, options.contour);
  if (fs::exists(file, ec)) {
    if (fs::is_directory(file, ec)) {
      end_progress_line();
      std::fprintf(stderr, "icomp dissim: %s: is a folder\n", file.c_str());
      return 1;
    }
    icomp::Expected<std::string> text = icomp::read_file(file, a.read.max_file_bytes);
    icomp::Expected<icomp::DissimilarityShard> old =
        text ? icomp::parse_dissimilarity_shard(*text, file) : icomp::Expected<icomp::DissimilarityShard>(text.error());
    const bool same = old && old->fingerprint == fingerprint && old->shard == shard && old->shards == shards;
    if (same && !a.force) {
      end_progress_line();
      std::fprintf(stderr, "icomp dissim: %s holds shard %lld/%lld of this collection already; nothing to do (--force recomputes it)\n",
                   file.c_str(), shard, shards);
      return 0;
    }
    if (!same && !a.force) {
      end_progress_line();
      std::fprintf(stderr, "icomp dissim: %s exists and is not shard %lld/%lld of this collection (%s); --force replaces it\n",
                   file.c_str(), shard, shards, old ? "another collection or other §4 options" : old.error().message.c_str());
      return 1;
    }
  }
  std::vector<icomp::Problem> warnings;
  icomp::Expected<icomp::DissimilaritySetup> setup = icomp::prepare_shape_dissimilarity(*collection, options, warnings, progress);
  if (!setup) {
    end_progress_line();
    std::fprintf(stderr, "icomp dissim: %s\n", setup.error().message.c_str());
    return 1;
  }
  const auto start = std::chrono::steady_clock::now();
  const std::vector<std::pair<int, int>> pairs =
      icomp::shard_pairs(static_cast<int>(collection->meshes.size()), static_cast<int>(shard - 1), static_cast<int>(shards));
  icomp::Expected<std::vector<icomp::PairDissimilarity>> values = icomp::shape_dissimilarities(*collection, *setup, options, pairs, progress);
  end_progress_line();
  if (!values) {
    std::fprintf(stderr, "icomp dissim: %s\n", values.error().message.c_str());
    return 1;
  }
  icomp::DissimilarityShard s;
  s.fingerprint = fingerprint;
  s.meshes = mesh_ids(*collection);
  s.borders = border_names(*setup);
  s.shard = static_cast<int>(shard);
  s.shards = static_cast<int>(shards);
  s.pairs = std::move(*values);
  // Written beside its name and renamed into place: a killed run leaves no half shard to merge.
  if (icomp::Status w = write_file_atomically(file, icomp::dissimilarity_shard_json(s), true); !w) {
    std::fprintf(stderr, "icomp dissim: %s\n", w.error().message.c_str());
    return 1;
  }
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::printf("shard %lld/%lld: %zu pairs of %zu meshes in %.1f s, written to %s\n", shard, shards, s.pairs.size(), s.meshes.size(),
              seconds, file.c_str());
  return 0;
}

int run_subset(const Args& args) {
  SubsetArgs a;
  std::vector<std::string> rest;
  auto usage_error = [](const std::string& message) {
    std::fprintf(stderr, "icomp subset: %s\n\n%s", message.c_str(), subset_usage);
    return 2;
  };
  if (std::string e = parse_common(args, {"--json"}, a, rest); !e.empty()) return usage_error(e);
  long long k = 0;
  double diversity = 0;
  bool json = false;
  std::string dissim_dir, out;
  for (size_t i = 0; i < rest.size(); ++i) {
    const bool has_value = i + 1 < rest.size();
    if (rest[i] == "-k" && has_value) {
      if (!parse_int(rest[++i], 1, 1000000, k)) return usage_error("-k needs a whole number ≥ 1");
    } else if (rest[i] == "--dissim" && has_value) dissim_dir = rest[++i];
    else if (rest[i] == "--diversity" && has_value) {
      if (!parse_double(rest[++i], 0, 1e6, diversity)) return usage_error("--diversity needs a number in 0..1e6");
    } else if (rest[i] == "--out" && has_value) out = rest[++i];
    else if (rest[i] == "--json") json = true;
    else return usage_error("unknown or incomplete option '" + rest[i] + "'");
  }
  if (k == 0) return usage_error("no -k given");
  const icomp::Progress progress = stderr_progress("icomp subset");
  icomp::Expected<icomp::Collection> collection = icomp::make_error(icomp::ErrorCode::Cancelled, "not loaded");
  if (int rc = load("subset", a, collection, progress)) return rc;
  const icomp::Collection& c = *collection;
  const int n = static_cast<int>(c.meshes.size());
  if (k > n) {
    end_progress_line();
    std::fprintf(stderr, "icomp subset: -k %lld but %s has %d meshes\n", k, a.collection.c_str(), n);
    return 1;
  }
  // The manifest's place is checked before any work, so a refusal costs nothing.
  std::error_code ec;
  if (out.empty()) {
    const std::string manifest = manifest_of(a.collection);
    const fs::path dir = manifest.empty() ? fs::path(a.collection) : fs::path(manifest).parent_path();
    out = (dir / ("subset-" + std::to_string(k) + ".json")).string();
  }
  if (const std::string problem = output_file_problem(out, a.force); !problem.empty()) {
    end_progress_line();
    std::fprintf(stderr, "icomp subset: %s: %s\n", out.c_str(), problem.c_str());
    return 1;
  }
  icomp::BuildOptions options;
  options.threads = a.threads;
  const std::string fingerprint = icomp::dissimilarity_fingerprint(c, options.contour);
  icomp::Expected<icomp::DissimilarityMatrix> matrix = icomp::make_error(icomp::ErrorCode::Cancelled, "not computed");
  if (!dissim_dir.empty()) {
    std::vector<icomp::DissimilarityShard> shards;
    std::vector<std::string> files;
    if (int rc = read_shards(dissim_dir, a.read, shards, files)) return rc;
    matrix = icomp::merge_dissimilarity_shards(shards, files, mesh_ids(c), fingerprint);
    if (!matrix) {
      end_progress_line();
      std::fprintf(stderr, "icomp subset: %s: %s\n", dissim_dir.c_str(), matrix.error().message.c_str());
      return 1;
    }
  } else {
    std::vector<icomp::Problem> warnings;
    icomp::Expected<icomp::DissimilaritySetup> setup = icomp::prepare_shape_dissimilarity(c, options, warnings, progress);
    icomp::Expected<std::vector<icomp::PairDissimilarity>> values =
        setup ? icomp::shape_dissimilarities(c, *setup, options, icomp::shard_pairs(n), progress)
              : icomp::Expected<std::vector<icomp::PairDissimilarity>>(setup.error());
    if (!values) {
      end_progress_line();
      std::fprintf(stderr, "icomp subset: %s\n", values.error().message.c_str());
      return 1;
    }
    icomp::DissimilarityShard all;
    all.fingerprint = fingerprint;
    all.meshes = mesh_ids(c);
    all.borders = border_names(*setup);
    all.pairs = std::move(*values);
    matrix = icomp::merge_dissimilarity_shards({all}, {"(computed here)"}, all.meshes, fingerprint);
    if (!matrix) return 1;
  }
  end_progress_line();
  icomp::SubsetOptions subset_options;
  subset_options.diversity_weight = diversity;
  Eigen::MatrixXd G;
  if (diversity > 0) G = icomp::shape_diversity_matrix(c.meshes);
  icomp::Expected<icomp::SubsetResult> best =
      icomp::most_compatible_subset(matrix->d_shape, static_cast<int>(k), subset_options, diversity > 0 ? &G : nullptr);
  if (!best) {
    std::fprintf(stderr, "icomp subset: %s\n", best.error().message.c_str());
    return 1;
  }
  if (!std::isfinite(best->max_dissimilarity)) {
    std::fprintf(stderr, "icomp subset: no %lld meshes of %s share a border each pair: no kit of %lld can be built\n", k,
                 a.collection.c_str(), k);
    return 1;
  }
  // The manifest is checked (it loads, and its collection can be built with k meshes) before it
  // takes its name.
  bool leads_out = false;
  icomp::Expected<std::string> manifest = subset_manifest(c, a.collection, best->members, out, static_cast<int>(k), leads_out);
  const std::string temporary = (fs::path(out).parent_path() / ("." + fs::path(out).filename().string() + ".tmp-" + std::to_string(::getpid()))).string();
  icomp::Status written = manifest ? icomp::write_file(temporary, *manifest) : icomp::Status(manifest.error());
  if (written) {
    icomp::CollectionReadOptions check = a.read;
    check.allow_outside = true;  // paths may lead back to the collection from another folder
    icomp::Expected<icomp::Collection> again = icomp::load_collection(temporary, {}, check);
    if (!again || !again->buildable() || static_cast<long long>(again->meshes.size()) != k)
      written = icomp::make_error(icomp::ErrorCode::Numerical, "the subset's manifest does not load as a buildable collection of " +
                                                                   std::to_string(k) + " meshes" +
                                                                   (again ? std::string() : ": " + again.error().message));
  }
  if (written) {
    fs::rename(temporary, out, ec);
    if (ec) written = icomp::make_error(icomp::ErrorCode::Io, out + ": cannot rename the new file into place: " + ec.message());
  }
  if (!written) {
    fs::remove(temporary, ec);
    std::fprintf(stderr, "icomp subset: %s\n", written.error().message.c_str());
    return 1;
  }
  std::vector<std::string> chosen;
  for (int m : best->members) chosen.push_back(c.mesh_id(m));
  if (json) {
    nlohmann::json j = {{"k", k},
                        {"subset", chosen},
                        {"score", best->score},
                        {"max_d_shape", best->max_dissimilarity},
                        {"diversity_weight", diversity},
                        {"min_diversity", best->min_diversity},
                        {"nodes", best->nodes},
                        {"optimal", best->optimal},
                        {"manifest", out},
                        {"matrix", icomp::dissimilarity_matrix_json(*matrix)}};
    std::printf("%s\n", j.dump(2).c_str());
  } else {
    std::string list;
    for (const std::string& id : chosen) list += (list.empty() ? "" : ", ") + id;
    std::printf("most compatible %lld of %d: %s\n", k, n, list.c_str());
    std::printf("largest pairwise D_shape %.6g%s; %lld search nodes%s\n", best->max_dissimilarity,
                diversity > 0 ? (", score " + std::to_string(best->score) + " with diversity " + std::to_string(best->min_diversity)).c_str() : "",
                best->nodes, best->optimal ? " (optimal)" : " (node limit reached: best found, not proven optimal)");
    std::printf("manifest written to %s (icomp build %s%s --out KIT)\n", out.c_str(), out.c_str(), leads_out ? " --allow-outside" : "");
  }
  return 0;
}

}  // namespace icomp_cli
