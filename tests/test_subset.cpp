// Most-compatible subset selection (§7.4): branch and bound against brute force, D_shape on
// generated creatures (symmetric, zero against itself, smallest for a near copy), the pair list's
// shards and their merge, and the diversity term's shape distributions.
#include <doctest/doctest.h>

#include <cmath>
#include <random>
#include <set>

#include "icomp/collection/build_collection.hpp"
#include "icomp/collection/example_creatures.hpp"
#include "icomp/subset/compatible_subset.hpp"
#include "icomp/subset/dissimilarity_json.hpp"
#include "icomp/subset/shape_dissimilarity.hpp"
#include "icomp/subset/shape_diversity.hpp"
#include "test_support.hpp"

namespace icomp_tests_subset {
using namespace icomp;

namespace {

// A symmetric matrix with zero diagonal: integers 0..levels-1 (many ties) or uniform reals.
Eigen::MatrixXd random_dissimilarity(int n, unsigned seed, int levels) {
  std::mt19937 random(seed);
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  Eigen::MatrixXd D = Eigen::MatrixXd::Zero(n, n);
  for (int a = 0; a < n; ++a)
    for (int b = a + 1; b < n; ++b)
      D(a, b) = D(b, a) = levels > 0 ? std::floor(uniform(random) * levels) : uniform(random);
  return D;
}

// Four creatures: 0..2 of the example family, 3 a near copy of 0 (every vertex moved by under
// 0.4% of the size), so the most compatible pair is known.
struct Creatures {
  Collection collection;
};

Creatures make_creatures() {
  ExampleOptions options;
  options.count = 3;
  auto meshes = example_creatures(options);
  REQUIRE(meshes);
  Mesh copy = (*meshes)[0];
  copy.name = "near_copy";
  for (Eigen::Index v = 0; v < copy.V.rows(); ++v) copy.V(v, 0) += 0.004 * std::sin(7.0 * copy.V(v, 1));
  meshes->push_back(copy);
  auto collection = build_collection(*meshes, CollectionOptions{});
  REQUIRE(collection);
  for (const Problem& p : collection->problems)
    if (p.severity == Severity::Error) MESSAGE(p.message);
  REQUIRE(collection->buildable());
  return {std::move(*collection)};
}

}  // namespace

TEST_CASE("branch and bound finds the subset brute force finds, for every k, with and without diversity") {
  int compared = 0;
  long long nodes = 0, brute_nodes = 0;
  for (int n = 1; n <= 10; ++n)
    for (unsigned seed = 1; seed <= 6; ++seed)
      for (int levels : {0, 3}) {
        const Eigen::MatrixXd D = random_dissimilarity(n, seed * 31 + n, levels);
        const Eigen::MatrixXd G = random_dissimilarity(n, seed * 97 + n, levels);
        for (int k = 1; k <= n; ++k)
          for (double mu : {0.0, 0.5}) {
            SubsetOptions options;
            options.diversity_weight = mu;
            const Eigen::MatrixXd* g = mu > 0 ? &G : nullptr;
            auto fast = most_compatible_subset(D, k, options, g);
            auto slow = brute_force_subset(D, k, options, g);
            REQUIRE(fast);
            REQUIRE(slow);
            CAPTURE(n);
            CAPTURE(seed);
            CAPTURE(levels);
            CAPTURE(k);
            CAPTURE(mu);
            CHECK(fast->optimal);
            CHECK(fast->members == slow->members);
            CHECK(fast->score == slow->score);
            CHECK(fast->max_dissimilarity == slow->max_dissimilarity);
            CHECK(static_cast<int>(fast->members.size()) == k);
            nodes += fast->complete;
            brute_nodes += slow->complete;
            ++compared;
          }
      }
  CHECK(compared == 2 * 6 * 2 * 55);
  MESSAGE("branch and bound scored " << nodes << " complete subsets where brute force scored " << brute_nodes);
  // The bound must prune: on these matrices it reaches fewer complete subsets than there are.
  CHECK(nodes < brute_nodes);
}

TEST_CASE("the subset search refuses what is not a dissimilarity matrix and gives up the proof at its node limit") {
  Eigen::MatrixXd D = random_dissimilarity(6, 5, 0);
  CHECK_FALSE(most_compatible_subset(D, 0));
  CHECK_FALSE(most_compatible_subset(D, 7));
  Eigen::MatrixXd asymmetric = D;
  asymmetric(0, 1) += 0.1;
  CHECK_FALSE(most_compatible_subset(asymmetric, 3));
  Eigen::MatrixXd negative = D;
  negative(2, 3) = negative(3, 2) = -1;
  CHECK_FALSE(most_compatible_subset(negative, 3));
  SubsetOptions tiny;
  tiny.max_nodes = 3;
  auto limited = most_compatible_subset(random_dissimilarity(10, 3, 0), 5, tiny);
  REQUIRE(limited);
  CHECK_FALSE(limited->optimal);
  CHECK(limited->members.size() == 5);  // the greedy seed at least
  // Meshes sharing no border (+infinity) never make the subset while others can.
  Eigen::MatrixXd with_gap = D;
  for (int b = 0; b < 6; ++b)
    if (b != 4) with_gap(4, b) = with_gap(b, 4) = std::numeric_limits<double>::infinity();
  auto avoided = most_compatible_subset(with_gap, 4);
  REQUIRE(avoided);
  CHECK(std::isfinite(avoided->max_dissimilarity));
  CHECK(std::find(avoided->members.begin(), avoided->members.end(), 4) == avoided->members.end());
}

TEST_CASE("shards cover every pair once, for any count") {
  for (int n = 0; n <= 9; ++n)
    for (int shards = 1; shards <= 10; ++shards) {
      std::set<std::pair<int, int>> seen;
      size_t total = 0;
      for (int s = 0; s < shards; ++s)
        for (const auto& p : shard_pairs(n, s, shards)) {
          CHECK(p.first < p.second);
          seen.insert(p);
          ++total;
        }
      CHECK(total == seen.size());
      CHECK(static_cast<int>(seen.size()) == n * (n - 1) / 2);
    }
}

TEST_CASE("D_shape is symmetric, zero for a mesh against itself and smallest for a near copy; the subset of two is that pair" *
          doctest::test_suite("heavy")) {
  const Creatures creatures = make_creatures();
  const Collection& c = creatures.collection;
  BuildOptions options;
  std::vector<Problem> warnings;
  auto setup = prepare_shape_dissimilarity(c, options, warnings);
  REQUIRE(setup);
  auto d = [&](int a, int b) {
    auto p = pair_shape_dissimilarity(c, *setup, options, a, b);
    REQUIRE(p);
    return *p;
  };
  const PairDissimilarity self = d(1, 1);
  CHECK(self.borders.size() >= 6);
  CHECK(self.d_shape >= 0);
  CHECK(self.d_shape <= 1e-12);
  const PairDissimilarity ab = d(0, 1), ba = d(1, 0);
  CHECK(ab.d_shape > 1e-6);
  CHECK(std::abs(ab.d_shape - ba.d_shape) <= 1e-9 * ab.d_shape);
  REQUIRE(ab.borders.size() == ba.borders.size());
  for (size_t i = 0; i < ab.borders.size(); ++i) CHECK(ab.borders[i].value >= 0);

  auto all = shape_dissimilarities(c, *setup, options, shard_pairs(4));
  REQUIRE(all);
  Eigen::MatrixXd D = Eigen::MatrixXd::Zero(4, 4);
  for (const PairDissimilarity& p : *all) D(p.a, p.b) = D(p.b, p.a) = p.d_shape;
  MESSAGE("D_shape of the creatures and the near copy of 0:\n" << D);
  CHECK(D(0, 1) == doctest::Approx(ab.d_shape).epsilon(1e-12));
  for (int a = 0; a < 4; ++a)
    for (int b = a + 1; b < 4; ++b)
      if (!(a == 0 && b == 3)) CHECK(D(0, 3) < D(a, b));
  auto best = most_compatible_subset(D, 2);
  REQUIRE(best);
  CHECK(best->members == std::vector<int>{0, 3});
  for (int k = 1; k <= 4; ++k) {
    auto fast = most_compatible_subset(D, k);
    auto slow = brute_force_subset(D, k);
    REQUIRE(fast);
    REQUIRE(slow);
    CHECK(fast->members == slow->members);
  }
}

TEST_CASE("shards of the pair matrix merge to the bytes one shard gives; missing pairs and other collections are named") {
  const std::vector<std::string> meshes = {"m0", "m1", "m2", "m3", "m4", "m5"};
  const std::vector<std::string> borders = {"head|torso", "leg|torso"};
  const int n = static_cast<int>(meshes.size());
  auto value = [](int a, int b) { return a == 1 && b == 4 ? std::numeric_limits<double>::infinity() : 0.1 * a + 1.0 / (3.0 + b); };
  auto shard_of = [&](int s, int count) {
    DissimilarityShard shard;
    shard.fingerprint = "00000000deadbeef";
    shard.meshes = meshes;
    shard.borders = borders;
    shard.shard = s + 1;
    shard.shards = count;
    for (const auto& [a, b] : shard_pairs(n, s, count)) {
      PairDissimilarity p;
      p.a = a;
      p.b = b;
      p.d_shape = value(a, b);
      if (std::isfinite(p.d_shape)) p.borders = {{0, p.d_shape * 0.5, false}, {1, p.d_shape * 1.5, a == 2}};
      shard.pairs.push_back(p);
    }
    // Through the file format and back, as icomp subset --dissim reads it.
    auto parsed = parse_dissimilarity_shard(dissimilarity_shard_json(shard), "shard.json");
    REQUIRE(parsed);
    CHECK(dissimilarity_shard_json(*parsed).size() > 0);
    return *parsed;
  };
  auto merged_text = [&](const std::vector<DissimilarityShard>& shards) {
    auto m = merge_dissimilarity_shards(shards, std::vector<std::string>(shards.size(), "f"), meshes, "00000000deadbeef");
    REQUIRE(m);
    return dissimilarity_matrix_json(*m).dump();
  };
  const std::string one = merged_text({shard_of(0, 1)});
  std::vector<DissimilarityShard> seven;
  for (int s = 0; s < 7; ++s) seven.push_back(shard_of(s, 7));
  CHECK(merged_text(seven) == one);
  CHECK(one.find("null") != std::string::npos);  // the pair sharing no border
  // Shard 3 of 7 lost: its pairs are named with the shard to rerun.
  std::vector<DissimilarityShard> six = seven;
  six.erase(six.begin() + 2);
  auto missing = merge_dissimilarity_shards(six, std::vector<std::string>(6, "f"), meshes, "00000000deadbeef");
  REQUIRE_FALSE(missing);
  CHECK(missing.error().message.find("are in no shard") != std::string::npos);
  CHECK(missing.error().message.find("of shard 3/7") != std::string::npos);
  CHECK(missing.error().message.find("(m0, m3)") != std::string::npos);  // pair 2 (0-based) of the row order
  auto other = merge_dissimilarity_shards(seven, std::vector<std::string>(7, "dissim-1-of-7.json"), meshes, "0000000000000001");
  REQUIRE_FALSE(other);
  CHECK(other.error().message.find("dissim-1-of-7.json: computed from another collection") != std::string::npos);
  // Two shards disagreeing on a pair.
  std::vector<DissimilarityShard> clash = {shard_of(0, 1), shard_of(0, 1)};
  clash[1].pairs[0].d_shape += 1;
  CHECK_FALSE(merge_dissimilarity_shards(clash, {"a", "b"}, meshes, "00000000deadbeef"));
  for (const char* bad : {"", "[]", "{\"icomp_dissim\": 2}", "{\"icomp_dissim\": 1, \"fingerprint\": 3}",
                          "{\"icomp_dissim\": 1, \"fingerprint\": \"x\", \"shard\": 2, \"shards\": 1, \"meshes\": [], \"borders\": [], \"pairs\": []}",
                          "{\"icomp_dissim\": 1, \"fingerprint\": \"x\", \"shard\": 1, \"shards\": 1, \"meshes\": [\"a\", \"b\"], \"borders\": [], "
                          "\"pairs\": [{\"a\": \"a\", \"b\": \"b\", \"d_shape\": -1, \"borders\": {}}]}"}) {
    auto parsed = parse_dissimilarity_shard(bad, "bad.json");
    CHECK_FALSE(parsed);
    if (!parsed) CHECK(parsed.error().message.rfind("bad.json: ", 0) == 0);
  }
}

TEST_CASE("the diversity term: D2 shape distributions tell different creatures apart, not a copy or a scaled copy") {
  ExampleOptions options;
  options.count = 3;
  options.cell_size = 0.13;
  auto meshes = example_creatures(options);
  REQUIRE(meshes);
  Mesh scaled = (*meshes)[0];
  scaled.V *= 2.5;
  meshes->push_back(scaled);
  meshes->push_back((*meshes)[1]);
  const Eigen::MatrixXd G = shape_diversity_matrix(*meshes);
  MESSAGE("G:\n" << G);
  CHECK((G - G.transpose()).cwiseAbs().maxCoeff() == 0);
  CHECK(G.diagonal().cwiseAbs().maxCoeff() == 0);
  CHECK(G(1, 4) == 0);         // the same mesh, the same samples
  CHECK(G(0, 3) < 0.05);        // scale does not count (sampling noise only)
  CHECK(G(0, 1) > 2 * G(0, 3)); // another creature does
  CHECK(G(0, 2) > 2 * G(0, 3));
  CHECK(G.maxCoeff() <= 1);
}

}  // namespace icomp_tests_subset
