// Tests of the solid synthesis engine (issue 3): PCA and ANN against brute force,
// k-coherence sets, determinism across thread counts, periodicity, histogram matching,
// the guidance hooks and option validation.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <optional>
#include <random>
#include <string>

#include "anatex/core/parallel.h"
#include "anatex/core/random.h"
#include "anatex/io/png_io.h"
#include "anatex/synth/metrics.h"
#include "anatex/synth/neighbourhood.h"
#include "anatex/synth/engine/schedule.h"
#include "anatex/synth/synth.h"

using namespace anatex;
using namespace anatex::synth;

namespace {

// A deterministic blob texture: noise background with random bright and dark discs.
Image2D blobExemplar(int w, int h, int channels, std::uint64_t seed = 7) {
  Image2D img(w, h, channels);
  std::vector<float> v(static_cast<std::size_t>(w) * h, 0.f);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) v[y * w + x] = 90.f + 30.f * static_cast<float>(uniform01(seed, 1, x, y));
  const int discs = w * h / 40;
  for (int d = 0; d < discs; ++d) {
    double cx = uniform01(seed, 2, d) * w, cy = uniform01(seed, 3, d) * h, r = 2 + 3 * uniform01(seed, 4, d);
    float val = uniform01(seed, 5, d) < 0.5 ? 40.f : 210.f;
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x)
        if ((x - cx) * (x - cx) + (y - cy) * (y - cy) < r * r) v[y * w + x] = val;
  }
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      for (int c = 0; c < channels; ++c)
        img.at(x, y, c) = static_cast<std::uint8_t>(std::clamp(v[y * w + x] * (1.0f - 0.15f * c), 0.f, 255.f));
  return img;
}

// validate() must throw an anatex::Error whose message names `flag`.
void expectRejectedNaming(const SynthOptions& o, const std::string& flag) {
  try {
    o.validate();
    ADD_FAILURE() << "accepted; expected an error naming " << flag;
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find(flag), std::string::npos) << e.what();
  }
}

SynthOptions smallOptions(int size, bool periodic) {
  SynthOptions o;
  o.size = size;
  o.periodic = periodic;
  o.levels = 2;
  o.iterations = {3, 2};
  o.exemplarSize = 0;
  return o;
}

std::vector<double> channelStats(const SynthResult& r, int c, bool stdev) {
  double s = 0, s2 = 0;
  std::size_t n = r.channels == 1 ? r.gray.size() : r.rgb.size();
  for (std::size_t v = 0; v < n; ++v) {
    double x = r.channels == 1 ? r.gray.data[v] : r.rgb.data[v][c];
    s += x;
    s2 += x * x;
  }
  double m = s / n;
  return {m, std::sqrt(std::max(0.0, s2 / n - m * m))};
}

std::vector<double> imageStats(const Image2D& img, int c) {
  double s = 0, s2 = 0;
  std::size_t n = static_cast<std::size_t>(img.width) * img.height;
  for (std::size_t p = 0; p < n; ++p) {
    double x = img.pixels[p * img.channels + c];
    s += x;
    s2 += x * x;
  }
  double m = s / n;
  return {m, std::sqrt(std::max(0.0, s2 / n - m * m))};
}

// The same options synthesised at one and at two threads (callers compare the bytes).
std::pair<SynthResult, SynthResult> atOneAndTwoThreads(const Exemplar& ex, const SynthOptions& o) {
  setThreadCount(1);
  SynthResult a = synthesize(ex, o);
  setThreadCount(2);
  SynthResult b = synthesize(ex, o);
  setThreadCount(0);
  return {std::move(a), std::move(b)};
}

// Every channel's mean within 1 % and standard deviation within 2 % of the exemplar's.
void expectHistogramOf(const SynthResult& a, const Exemplar& ex) {
  for (int c = 0; c < 3; ++c) {
    auto s = channelStats(a, c, true);
    auto e = imageStats(ex.image, c);
    EXPECT_NEAR(s[0], e[0], 0.01 * e[0]) << "channel " << c;
    EXPECT_NEAR(s[1], e[1], 0.02 * e[1]) << "channel " << c;
  }
}

}  // namespace

TEST(SynthPca, RecoversLowRankStructureAndIsOrthonormal) {
  // 2000 samples in 24-D with a decaying spectrum sigma_i = exp(-i/3).
  const int n = 2000, D = 24;
  Eigen::MatrixXf rows(n, D);
  for (int i = 0; i < n; ++i)
    for (int d = 0; d < D; ++d) rows(i, d) = static_cast<float>(normal01(3, i, d) * std::exp(-d / 3.0) + 5.0);
  Pca p = Pca::fit(rows, 0.95, 32);
  ASSERT_GE(p.explained, 0.95);
  ASSERT_LT(p.dims(), D);
  Eigen::MatrixXf I = p.basis.transpose() * p.basis;
  EXPECT_LT((I - Eigen::MatrixXf::Identity(p.dims(), p.dims())).norm(), 1e-4);
  // The leading component is the first coordinate axis (largest variance), up to sign.
  EXPECT_GT(std::abs(p.basis(0, 0)), 0.95);
  // Projected variances equal the eigenvalues; the brute-force projection agrees.
  Eigen::MatrixXf y = p.project(rows);
  for (int c = 0; c < p.dims(); ++c) {
    double var = (y.col(c).array() - y.col(c).mean()).square().sum() / (n - 1);
    EXPECT_NEAR(var, p.variance[c], 1e-2 * p.variance[0]);
  }
  std::vector<float> one(p.dims());
  p.project(rows.row(17).eval().data(), one.data());
  for (int c = 0; c < p.dims(); ++c) EXPECT_NEAR(one[c], y(17, c), 1e-3);
}

TEST(SynthAnn, ExactAndApproximateSearchAgainstBruteForce) {
  const int n = 3000, d = 12, Q = 300;
  std::vector<float> pts(static_cast<std::size_t>(n) * d), qs(static_cast<std::size_t>(Q) * d);
  for (int i = 0; i < n * d; ++i) pts[i] = static_cast<float>(normal01(11, i) * std::exp(-(i % d) / 6.0));
  for (int i = 0; i < Q * d; ++i) qs[i] = static_cast<float>(normal01(12, i) * std::exp(-(i % d) / 6.0));
  AnnIndex ann;
  ann.build(pts.data(), n, d);
  ASSERT_EQ(ann.size(), n);
  int exactHits = 0, approxHits = 0;
  for (int q = 0; q < Q; ++q) {
    int best = -1;
    float bd = 1e30f;
    for (int i = 0; i < n; ++i) {
      float acc = 0;
      for (int t = 0; t < d; ++t) acc += (pts[i * d + t] - qs[q * d + t]) * (pts[i * d + t] - qs[q * d + t]);
      if (acc < bd) bd = acc, best = i;
    }
    int idx[3];
    float dist[3];
    ASSERT_EQ(ann.knn(&qs[q * d], 3, 0.f, idx, dist), 3);
    exactHits += idx[0] == best;
    EXPECT_NEAR(dist[0], bd, 1e-4f * std::max(1.f, bd));
    EXPECT_LE(dist[0], dist[1]);
    ann.knn(&qs[q * d], 1, 1.f, idx, dist);
    approxHits += idx[0] == best;
    EXPECT_LE(std::sqrt(dist[0]), 2.0f * std::sqrt(bd) + 1e-5f);  // (1 + eps) bound
  }
  EXPECT_EQ(exactHits, Q);
  EXPECT_GE(approxHits, Q * 7 / 10);
}

// nearestWhere (the exemplar's own figure: the nearest non-overlapping neighbourhood) is
// the brute-force nearest among the kept points, also when every near point is skipped.
TEST(SynthAnn, NearestWhereSkipsRejectedPointsExactly) {
  const int n = 2000, d = 10, Q = 200;
  std::vector<float> pts(static_cast<std::size_t>(n) * d);
  for (int i = 0; i < n * d; ++i) pts[i] = static_cast<float>(normal01(21, i) * std::exp(-(i % d) / 5.0));
  AnnIndex ann;
  ann.build(pts.data(), n, d);
  auto d2 = [&](int i, int j) {
    float acc = 0;
    for (int t = 0; t < d; ++t) acc += (pts[i * d + t] - pts[j * d + t]) * (pts[i * d + t] - pts[j * d + t]);
    return acc;
  };
  for (int q = 0; q < Q; ++q) {
    const int id = (q * 37) % n;
    // Reject the query itself and its 100 nearest points: the search must go past them.
    std::vector<int> order(n);
    for (int i = 0; i < n; ++i) order[i] = i;
    std::sort(order.begin(), order.end(), [&](int a, int b) { return d2(id, a) < d2(id, b); });
    std::vector<char> rejected(n, 0);
    for (int r = 0; r <= 100; ++r) rejected[order[r]] = 1;
    float got = -1;
    const int best = ann.nearestWhere(&pts[id * d], [&](int t) { return !rejected[t]; }, &got);
    ASSERT_GE(best, 0);
    EXPECT_FALSE(rejected[best]);
    EXPECT_NEAR(got, d2(id, order[101]), 1e-4f * std::max(1.f, got));
    EXPECT_NEAR(d2(id, best), d2(id, order[101]), 1e-4f * std::max(1.f, got));
  }
  EXPECT_EQ(ann.nearestWhere(&pts[0], [](int) { return false; }, nullptr), -1);
}

TEST(SynthExemplar, NeighbourhoodsPcaAndCoherenceSets) {
  Image2D img = blobExemplar(40, 36, 3);
  ExemplarLevelOptions o;
  o.coherenceK = 4;
  o.coherenceSeparation = 4;
  ExemplarLevel L = buildExemplarLevel(toFloat(img), o);
  // Valid anchors: x in [4, 40-4], y in [4, 36-4].
  EXPECT_EQ(static_cast<int>(L.anchorPixel.size()), (40 - 7) * (36 - 7));
  EXPECT_EQ(L.anchorAt(3, 10), -1);
  ASSERT_GE(L.anchorAt(4, 4), 0);
  // The neighbourhood vector's first tap is pixel (x-4, y-4).
  std::vector<float> nb(L.dimension());
  int id = L.anchorAt(10, 12);
  L.neighbourhood(id, nb.data());
  EXPECT_EQ(nb[0], img.at(6, 8, 0));
  EXPECT_EQ(nb[(7 * 8 + 7) * 3 + 2], img.at(13, 15, 2));
  EXPECT_TRUE(L.pca.explained >= 0.95 - 1e-9 || L.pca.dims() == o.pcaMaxDims) << L.pca.explained;
  // k-coherence partners keep their distance from the anchor.
  for (int a = 0; a < static_cast<int>(L.anchorPixel.size()); ++a)
    for (int k = 0; k < 4; ++k) {
      int q = L.coherence[a * 4 + k];
      if (q == a) continue;
      EXPECT_GE(std::max(std::abs(L.anchorX(q) - L.anchorX(a)), std::abs(L.anchorY(q) - L.anchorY(a))), 4);
    }
}

TEST(SynthExemplar, SignedDistanceOfADisc) {
  Image2D m(21, 21, 1, 0);
  for (int y = 0; y < 21; ++y)
    for (int x = 0; x < 21; ++x)
      if ((x - 10) * (x - 10) + (y - 10) * (y - 10) <= 25) m.at(x, y, 0) = 255;
  FloatImage sd = signedDistance(m);
  EXPECT_LT(sd.at(10, 10, 0), -4.0f);  // inside, ~5 from the edge
  EXPECT_GT(sd.at(0, 0, 0), 8.0f);     // outside, far
  EXPECT_NEAR(sd.at(10, 10 - 5, 0), -0.5f, 0.01f);  // boundary pixel inside
  EXPECT_NEAR(sd.at(10, 10 - 6, 0), 0.5f, 0.01f);   // first pixel outside
}

TEST(SynthOptions, ValidateNamesTheFlag) {
  SynthOptions o;
  o.size = 30;
  expectRejectedNaming(o, "--size");
  o = SynthOptions{};
  o.iterations = {1, 2};
  EXPECT_THROW(o.validate(), Error);
  o = SynthOptions{};
  o.r = 0;
  expectRejectedNaming(o, "--r");
  o = SynthOptions{};
  o.axes = {false, false, false};
  EXPECT_THROW(o.validate(), Error);
}

TEST(SynthEngine, SameBytesAtOneAndTwoThreads) {
  Exemplar ex;
  ex.image = blobExemplar(48, 48, 3);
  SynthOptions o = smallOptions(32, true);
  auto [a, b] = atOneAndTwoThreads(ex, o);
  ASSERT_EQ(a.channels, 3);
  ASSERT_EQ(a.rgb.size(), b.rgb.size());
  EXPECT_TRUE(a.rgb.data == b.rgb.data);
  ASSERT_EQ(a.iterations.size(), b.iterations.size());
  for (std::size_t i = 0; i < a.iterations.size(); ++i) EXPECT_EQ(a.iterations[i].energy, b.iterations[i].energy);
  // A different seed gives a different solid.
  o.seed = 2;
  SynthResult c = synthesize(ex, o);
  EXPECT_FALSE(a.rgb.data == c.rgb.data);
}

// The falloff in every step (SynthOptions::falloffEveryIteration, what the region atlas
// sets): deterministic across thread counts, histogram kept, and it changes the solid.
// With it the energy falls within each level, from the level's entry (after the
// upsampling projection) on, and ends below the flat weighting's (same gray exemplar as
// EnergyFallsWithinEachLevel).
TEST(SynthEngine, FalloffInEveryStepIsDeterministicAndMatchesTheHistogram) {
  Exemplar ex;
  ex.image = blobExemplar(48, 48, 3);
  SynthOptions o = smallOptions(32, true);
  o.falloffEveryIteration = true;
  auto [a, b] = atOneAndTwoThreads(ex, o);
  ASSERT_EQ(a.rgb.size(), b.rgb.size());
  EXPECT_TRUE(a.rgb.data == b.rgb.data);
  expectHistogramOf(a, ex);
  SynthOptions flat = o;
  flat.falloff = 0;  // flat weights in every step
  EXPECT_FALSE(synthesize(ex, flat).rgb.data == a.rgb.data);
  o.iterations = {4, 3};
  Exemplar gray;
  gray.image = blobExemplar(48, 48, 1);
  SynthResult r = synthesize(gray, o);
  for (const auto& it : r.iterations) std::printf("level %d it %d energy %.3f\n", it.level, it.iteration, it.energy);
  for (std::size_t i = 1; i < r.iterations.size(); ++i)
    if (r.iterations[i].level == r.iterations[i - 1].level)
      EXPECT_LE(r.iterations[i].energy, r.iterations[i - 1].energy * 1.02) << "iteration record " << i;
  flat.iterations = o.iterations;
  EXPECT_LT(r.iterations.back().energy, synthesize(gray, flat).iterations.back().energy);
  SynthOptions bad;
  bad.falloff = -1;
  expectRejectedNaming(bad, "--falloff");
}

// Every level of K iterations records K + 1 energies: record 0 measures the solid the
// level starts from (a finer level's after its upsampling projection), records 1..K the
// solid after each iteration (K: the level's output). The energy falls at every record
// of every level (2 % slack: the k-coherence search is approximate). A finer level also
// records the interpolated coarser solid's energy, often below the entry: Kopf's energy
// rates blur low (docs/synthesis.md, "Energy report"). The normalised energy (divided by
// the exemplar level's own figure) and the per-level summary are filled in.
TEST(SynthEngine, EnergyFallsWithinEachLevel) {
  Exemplar ex;
  ex.image = blobExemplar(48, 48, 1);
  SynthOptions o = smallOptions(32, true);
  o.iterations = {4, 3};
  SynthResult r = synthesize(ex, o);
  ASSERT_EQ(r.iterations.size(), (4u + 1u) + (3u + 1u));
  for (const auto& it : r.iterations)
    std::printf("level %d it %d energy %.3f normalised %.3f\n", it.level, it.iteration, it.energy, it.normalisedEnergy);
  for (std::size_t i = 1; i < r.iterations.size(); ++i) {
    EXPECT_GT(r.iterations[i].normalisedEnergy, 0.0);
    if (r.iterations[i].level == r.iterations[i - 1].level)
      EXPECT_LE(r.iterations[i].energy, r.iterations[i - 1].energy * 1.02) << "iteration record " << i;
  }
  EXPECT_LT(r.iterations[4].energy, r.iterations[0].energy);  // level 0: output below the random start
  EXPECT_LT(r.iterations[8].energy, r.iterations[5].energy);  // level 1: output below its entry
  EXPECT_EQ(r.levels[0].interpolatedEnergy, 0.0);             // the coarsest level is not upsampled
  EXPECT_GT(r.levels[1].interpolatedEnergy, 0.0);
  EXPECT_NEAR(r.levels[1].interpolatedNormalised, r.levels[1].interpolatedEnergy / r.levels[1].exemplarOwn, 1e-9);
  ASSERT_EQ(r.levels.size(), 2u);
  for (int l = 0; l < 2; ++l) {
    const LevelRecord& L = r.levels[l];
    EXPECT_EQ(L.size, 16 << l);
    EXPECT_GT(L.exemplarOwn, 0.0);
    const std::size_t last = l == 0 ? 4 : 8, first = l == 0 ? 0 : 5;
    EXPECT_EQ(r.iterations[last].iteration, o.iterations[l]);
    EXPECT_DOUBLE_EQ(L.finalEnergy, r.iterations[last].energy);
    EXPECT_DOUBLE_EQ(L.entryEnergy, r.iterations[first].energy);
    EXPECT_NEAR(L.finalNormalised, L.finalEnergy / L.exemplarOwn, 1e-9);
  }
  nlohmann::json j = r.toJson();
  ASSERT_EQ(j["levels"].size(), 2u);
  EXPECT_TRUE(j["levels"][1].contains("interpolated_energy"));
  EXPECT_TRUE(j["iterations"][0].contains("normalised_energy"));
}

TEST(SynthEngine, HistogramMatchesTheExemplar) {
  Exemplar ex;
  ex.image = blobExemplar(48, 48, 3);
  SynthOptions o = smallOptions(32, false);
  o.levels = 1;
  o.iterations = {4};
  SynthResult r = synthesize(ex, o);
  for (int c = 0; c < 3; ++c) {
    auto s = channelStats(r, c, true);
    auto e = imageStats(ex.image, c);
    EXPECT_NEAR(s[0], e[0], 0.01 * e[0]) << "channel " << c;
    EXPECT_NEAR(s[1], e[1], 0.02 * e[1]) << "channel " << c;
  }
  EXPECT_GT(r.coverage[2], 0.5);
}

namespace {
// Mean distance from z-slice neighbourhoods at the given x centres (all y, some z) to
// their nearest exemplar neighbourhood (exact search), sampling the solid with wrap-around.
double sliceEnergy(const SynthResult& r, const ExemplarLevel& E, const std::vector<int>& xs) {
  const int n = r.gray.grid.size[0], N = 8, h = 4;
  double sum = 0;
  int count = 0;
  std::vector<float> q(N * N), y(E.pca.dims()), full(N * N);
  for (int z = 0; z < n; z += 3)
    for (int cy = h; cy <= n - h; cy += 2)
      for (int cx : xs) {
        for (int b = 0; b < N; ++b)
          for (int t = 0; t < N; ++t) {
            int x = ((cx + t - h) % n + n) % n, yy = ((cy + b - h) % n + n) % n;
            q[b * N + t] = r.gray.at(x, yy, z);
          }
        E.pca.project(q.data(), y.data());
        int idx;
        float d2;
        E.ann.knn(y.data(), 1, 0.f, &idx, &d2);
        E.neighbourhood(idx, full.data());
        double acc = 0;
        for (int t = 0; t < N * N; ++t) acc += (q[t] - full[t]) * (q[t] - full[t]);
        sum += std::sqrt(acc / (N * N));
        ++count;
      }
  return sum / count;
}
}  // namespace

TEST(SynthEngine, PeriodicSolidWrapsAround) {
  Exemplar ex;
  ex.image = blobExemplar(48, 48, 1);
  SynthOptions o = smallOptions(32, true);
  o.iterations = {3, 3};
  SynthResult per = synthesize(ex, o);
  o.periodic = false;
  SynthResult bnd = synthesize(ex, o);
  ExemplarLevelOptions lo;
  lo.coherenceK = 0;
  ExemplarLevel E = buildExemplarLevel(toFloat(ex.image), lo);
  // Centres whose x-window straddles the x = 0 / x = 31 border vs interior ones.
  const std::vector<int> wrap = {0, 1, 30, 31}, inner = {12, 14, 16, 18};
  double pw = sliceEnergy(per, E, wrap), pi = sliceEnergy(per, E, inner);
  double bw = sliceEnergy(bnd, E, wrap), bi = sliceEnergy(bnd, E, inner);
  EXPECT_LT(pw, 1.25 * pi) << "periodic: wrap " << pw << " vs interior " << pi;
  EXPECT_GT(bw / bi, pw / pi) << "the bounded solid does not wrap: " << bw << " / " << bi;
}

TEST(SynthEngine, PerDirectionExemplarsAndFreeAxis) {
  Exemplar a, b;
  a.image = blobExemplar(40, 40, 1, 3);
  b.image = blobExemplar(40, 40, 1, 4);
  SynthOptions o = smallOptions(32, true);
  o.axes = {true, true, false};
  SynthResult r = synthesize({&a, &b, nullptr}, o);
  EXPECT_EQ(r.channels, 1);
  EXPECT_EQ(r.pcaDims[2], 0);
  EXPECT_GT(r.pcaDims[0], 0);
  EXPECT_GT(r.coverage[0], 0.3);
  EXPECT_GT(r.coverage[1], 0.3);
  // Missing exemplar for a constrained axis.
  o.axes = {true, true, true};
  EXPECT_THROW(synthesize({&a, &b, nullptr}, o), Error);
}

TEST(SynthGuidance, MaskLimitsTheOutput) {
  Exemplar ex;
  ex.image = blobExemplar(40, 40, 1);
  SynthOptions o = smallOptions(32, false);
  Grid g;
  g.size = {32, 32, 32};
  Volume<std::uint8_t> mask(g, 0);
  for (int z = 8; z < 24; ++z)
    for (int y = 8; y < 24; ++y)
      for (int x = 8; x < 24; ++x) mask.at(x, y, z) = 1;
  Guidance gd;
  gd.mask = &mask;
  SynthResult r = synthesize(ex, o, gd);
  std::size_t outsideNonZero = 0, insideZero = 0;
  for (std::size_t v = 0; v < mask.size(); ++v) {
    if (!mask.data[v] && r.gray.data[v] != 0) ++outsideNonZero;
    if (mask.data[v] && r.gray.data[v] == 0) ++insideZero;
  }
  EXPECT_EQ(outsideNonZero, 0u);
  EXPECT_LT(insideZero, mask.size() / 100);
}

TEST(SynthGuidance, IdentityFramesMatchTheAxisAlignedPath) {
  Exemplar ex;
  ex.image = blobExemplar(32, 32, 1);
  SynthOptions o;
  o.size = 16;
  o.periodic = true;
  o.levels = 1;
  o.iterations = {2};
  o.exemplarSize = 0;
  o.solver = Solver::Average;
  Grid g;
  g.size = {16, 16, 16};
  Volume<Mat3f> frames(g, Mat3f{1, 0, 0, 0, 1, 0, 0, 0, 1});
  Guidance gd;
  gd.frames = &frames;
  SynthResult plain = synthesize(ex, o), framed = synthesize(ex, o, gd);
  double diff = 0;
  for (std::size_t v = 0; v < plain.gray.size(); ++v) diff += std::abs(plain.gray.data[v] - framed.gray.data[v]);
  EXPECT_LT(diff / plain.gray.size(), 1.0);
  // A 90-degree rotation about z swaps the roles of x and y: still a valid solid.
  Volume<Mat3f> rot(g, Mat3f{0, 1, 0, -1, 0, 0, 0, 0, 1});
  gd.frames = &rot;
  SynthResult rotated = synthesize(ex, o, gd);
  auto s = channelStats(rotated, 0, true);
  auto e = imageStats(ex.image, 0);
  EXPECT_NEAR(s[0], e[0], 0.02 * e[0]);
}

TEST(SynthGuidance, TransitionValuesRestrictCandidates) {
  // Left half black (e_t = 0), right half textured and bright (e_t = 1); every voxel asks
  // for e_t = 1, so the solid must come from the right half only.
  Image2D img = blobExemplar(64, 32, 1);
  FloatImage et(64, 32, 1);
  for (int y = 0; y < 32; ++y)
    for (int x = 0; x < 64; ++x) {
      if (x < 32) img.at(x, y, 0) = 0;
      else img.at(x, y, 0) = std::max<std::uint8_t>(img.at(x, y, 0), 30);
      // e_t is 1 only where the whole 8 x 8 window of the anchor is in the right half.
      et.at(x, y, 0) = x < 36 ? 0.f : 1.f;
    }
  Exemplar ex;
  ex.image = img;
  ex.transition = et;
  SynthOptions o = smallOptions(16, true);
  o.levels = 1;
  o.iterations = {3};
  o.histograms = false;
  Grid g;
  g.size = {16, 16, 16};
  Volume<float> st(g, 1.f);
  Guidance gd;
  gd.transitionValue = &st;
  gd.transitionThreshold = 0.5f;
  SynthResult r = synthesize(ex, o, gd);
  std::size_t dark = 0;
  for (auto v : r.gray.data) dark += v < 15;
  EXPECT_LT(dark, r.gray.size() / 50) << "voxels drawn from the forbidden half";
}

// A shared exemplar (../shared/data/exemplars/NAME.png), or nothing when ../shared is
// absent (the caller skips).
namespace {
std::optional<Exemplar> sharedExemplar(const std::string& name) {
  const std::string path = ANATEX_SOURCE_DIR "/../shared/data/exemplars/" + name + ".png";
  if (!std::filesystem::exists(path)) return std::nullopt;
  Exemplar ex;
  ex.image = readImage2D(path);
  return ex;
}

// Metrics at spacing 1 only, on fewer samples, of periodic solids: enough to compare two.
MetricsOptions quickMetrics() {
  MetricsOptions mo;
  mo.spacings = {1};
  mo.samplesPerOrientation = 1500;
  mo.exemplarSamples = 600;
  mo.periodic = true;
  return mo;
}

// The solid's mean within 1 % and its standard deviation within 2 % of the prepared
// exemplar's (channel 0).
void expectExemplarHistogram(const SynthResult& r, const Exemplar& ex, int exemplarSize) {
  const Image2D prep = preparedExemplar(ex.image, exemplarSize);
  auto s = channelStats(r, 0, true);
  auto e = imageStats(prep, 0);
  EXPECT_NEAR(s[0], e[0], 0.01 * e[0]);
  EXPECT_NEAR(s[1], e[1], 0.02 * e[1]);
}
}  // namespace

TEST(SynthEngine, RealExemplarGravelHistogram) {
  const std::optional<Exemplar> gravel = sharedExemplar("gravel");
  if (!gravel) GTEST_SKIP() << "exemplar not found: ../shared/data/exemplars/gravel.png";
  const Exemplar& ex = *gravel;
  SynthOptions o;
  o.size = 32;
  o.levels = 2;
  o.iterations = {3, 2};
  o.periodic = true;
  SynthResult r = synthesize(ex, o);
  Image2D prep = preparedExemplar(ex.image, o.exemplarSize);
  EXPECT_EQ(prep.width, 128);
  auto s = channelStats(r, 0, true);
  auto e = imageStats(prep, 0);
  EXPECT_NEAR(s[0], e[0], 0.01 * e[0]);
  EXPECT_NEAR(s[1], e[1], 0.02 * e[1]);
}


namespace {
// Large dark cells on a bright background, both with a little noise: a structured exemplar
// whose region borders run in every direction.
Image2D cellExemplar(int w, int h, std::uint64_t seed) {
  Image2D img(w, h, 1);
  std::vector<float> v(static_cast<std::size_t>(w) * h);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) v[y * w + x] = 190.f + 20.f * static_cast<float>(uniform01(seed, 1, x, y));
  const int discs = w * h / 150;
  for (int d = 0; d < discs; ++d) {
    double cx = uniform01(seed, 2, d) * w, cy = uniform01(seed, 3, d) * h, r = 4 + 5 * uniform01(seed, 4, d);
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x)
        if ((x - cx) * (x - cx) + (y - cy) * (y - cy) < r * r)
          v[y * w + x] = 50.f + 20.f * static_cast<float>(uniform01(seed, 6, x, y));
  }
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) img.at(x, y, 0) = static_cast<std::uint8_t>(std::clamp(v[y * w + x], 0.f, 255.f));
  return img;
}

// The seam tests' case: a 32^3 periodic solid (iterations 4 3) of a 64 x 64 cell
// exemplar, and its `anatex metrics` figures at tap spacings 1 and 2.
struct SeamCase {
  Exemplar ex;
  MetricsOptions mo;
  SynthOptions o = smallOptions(32, true);
  SeamCase() {
    ex.image = cellExemplar(64, 64, 5);
    mo.exemplarSize = 0;
    mo.spacings = {1, 2};
    mo.samplesPerOrientation = 400;
    mo.exemplarSamples = 200;
    mo.periodic = true;
    o.iterations = {4, 3};
  }
  nlohmann::json figures(const SynthOptions& opt) const {
    SynthResult r = synthesize(ex, opt);
    return computeMetrics(toSamples(r.gray), {&ex.image, &ex.image, &ex.image}, mo);
  }
};
}  // namespace

// The default (--start-falloff 0.15 in the first iterations of each level) leaves no seams
// on the centre lattice. Window borders fall between voxels 2k + 1 and 2k + 2, so blocky
// seams show as a larger mean difference across odd edges than across even ones (the
// metrics' gradient parity ratio), and as an excess of axis-aligned strong edges. The
// flat-weight solver of before (--start-falloff 0) shows both on this exemplar, which
// makes sure that the statistic sees seams.
TEST(SynthEngine, DefaultHasNoLatticeAlignedSeams) {
  const SeamCase c;
  nlohmann::json def = c.figures(c.o);
  SynthOptions flat = c.o;
  flat.falloff = 0;
  nlohmann::json old = c.figures(flat);
  const double pDef = def["gradient"]["parity_worst"].get<double>(), pOld = old["gradient"]["parity_worst"].get<double>();
  const double aDef = def["axis_aligned_edges"]["2"]["ratio"].get<double>();
  const double aOld = old["axis_aligned_edges"]["2"]["ratio"].get<double>();
  std::printf("parity default %.3f flat %.3f; axis-aligned edges (s2) default %.3f flat %.3f\n", pDef, pOld, aDef, aOld);
  EXPECT_LT(pDef, 1.45);
  EXPECT_GT(pOld, 1.6);
  EXPECT_LT(aDef, 1.12);
  EXPECT_GT(aOld, aDef + 0.08);
  EXPECT_LT(def["spectrum"]["1"]["axes"].get<double>(), old["spectrum"]["1"]["axes"].get<double>());
}

// The symmetric footprint (--symmetric-footprint, docs/synthesis.md, "Solve"): with flat
// weights, where the even window's footprint leaves lattice seams (the test above), the
// N + 1 tap footprint with half-weight ends leaves none: the parity ratio near 1, far below
// the plain footprint's. The same bytes at one and two threads (periodic and bounded), the
// histogram kept, and with the default start falloff it changes the solid.
TEST(SynthEngine, SymmetricFootprintLeavesNoLatticeSeamsWithFlatWeights) {
  const SeamCase c;
  SynthOptions flat = c.o;
  flat.falloff = 0;
  SynthOptions sym = flat;
  sym.symmetricFootprint = true;
  auto parity = [&](const SynthOptions& opt) { return c.figures(opt)["gradient"]["parity_worst"].get<double>(); };
  const double pFlat = parity(flat), pSym = parity(sym);
  std::printf("parity flat %.3f, flat with the symmetric footprint %.3f\n", pFlat, pSym);
  EXPECT_GT(pFlat, 1.6);
  EXPECT_LT(pSym, 1.2);
  Exemplar rgb;
  rgb.image = blobExemplar(48, 48, 3);
  SynthOptions o = smallOptions(32, true);
  o.symmetricFootprint = true;
  SynthOptions bounded = o;
  bounded.periodic = false;
  bounded.levels = 1;
  bounded.iterations = {4};
  for (const SynthOptions& s : {o, bounded}) {
    auto [a, b] = atOneAndTwoThreads(rgb, s);
    EXPECT_TRUE(a.rgb.data == b.rgb.data);
    expectHistogramOf(a, rgb);
    SynthOptions plain = s;
    plain.symmetricFootprint = false;
    EXPECT_FALSE(synthesize(rgb, plain).rgb.data == a.rgb.data);
  }
}

// The schedule (engine/schedule.h): which steps use the falloff, the repeats' blend and
// the band transfer, per solver; the default falloff is deterministic, keeps the
// histogram and changes the solid.
TEST(SynthEngine, ScheduleAndStartFalloff) {
  SynthOptions o;  // Solver::Best, 3 levels, 6 3 2
  std::vector<engine::LevelPlan> plan = engine::schedule(o, {});
  ASSERT_EQ(plan.size(), 3u);
  EXPECT_TRUE(plan[0].ann);
  EXPECT_FALSE(plan[1].ann);
  ASSERT_EQ(plan[0].steps.size(), 6u);
  ASSERT_EQ(plan[1].steps.size(), 4u);  // the projection, then 3 iterations
  for (int i = 0; i < 6; ++i) EXPECT_EQ(plan[0].steps[i].solve.falloff > 0, i < 3) << i;
  EXPECT_GT(plan[1].steps[0].solve.falloff, 0);  // the projection
  EXPECT_EQ(plan[1].steps[0].iteration, -1);
  for (int i = 1; i < 4; ++i) EXPECT_EQ(plan[1].steps[i].solve.falloff, 0) << i;
  for (const auto& P : plan)
    for (std::size_t i = 0; i < P.steps.size(); ++i) {
      EXPECT_EQ(P.steps[i].solve.axisBlend, &P == &plan.back() && i + 1 == P.steps.size());
      EXPECT_FALSE(P.steps[i].bandTransfer);
    }
  EXPECT_EQ(plan[2].finalKey, 3);
  // with frames the blend is off
  Grid g;
  g.size = {64, 64, 64};
  Volume<Mat3f> frames(g, Mat3f{1, 0, 0, 0, 1, 0, 0, 0, 1});
  Guidance gd;
  gd.frames = &frames;
  EXPECT_FALSE(engine::schedule(o, gd).back().steps.back().solve.axisBlend);
  // the average schedule with 3 levels: the finest level's last 4 of 8 iterations flat
  SynthOptions avg;
  useAverageSchedule(avg, 3);
  plan = engine::schedule(avg, {});
  ASSERT_EQ(plan[2].steps.size(), 9u);
  for (int i = 1; i < 9; ++i) EXPECT_EQ(plan[2].steps[i].solve.falloff > 0, i <= 4) << i;
  for (const auto& s : plan[0].steps) EXPECT_GT(s.solve.falloff, 0);
  EXPECT_FALSE(plan[0].ann);
  for (int i = 0; i < 6; ++i) EXPECT_EQ(plan[0].steps[i].bandTransfer, i == 4) << i;
  for (const auto& s : plan[1].steps) EXPECT_TRUE(s.bandTransfer);
  for (const auto& P : plan)
    for (const auto& s : P.steps) EXPECT_FALSE(s.solve.axisBlend);
  // the falloff: deterministic, histogram kept, and it changes the solid
  Exemplar ex;
  ex.image = blobExemplar(48, 48, 3);
  SynthOptions so = smallOptions(32, true);
  auto [a, b] = atOneAndTwoThreads(ex, so);
  EXPECT_TRUE(a.rgb.data == b.rgb.data);
  expectHistogramOf(a, ex);
  SynthOptions noFalloff = so;
  noFalloff.falloff = 0;
  EXPECT_FALSE(synthesize(ex, noFalloff).rgb.data == a.rgb.data);
  // a plan of one's own must fit the options
  plan = engine::schedule(so, {});
  plan.back().steps.pop_back();
  EXPECT_THROW(engine::Session({&ex, &ex, &ex}, so, {}, plan), Error);
}

// The repeats' blend (engine/solve.h; the finest level's last iteration of Solver::Best
// blends the orientations' best proposals at voxels that would repeat their lower
// neighbour's exemplar pixel): fewer identical neighbours than the same plan copying
// everywhere, and the same bytes at one and two threads.
TEST(SynthEngine, RepeatsBlendBreaksRepeatsAndIsDeterministic) {
  Exemplar ex;
  ex.image = cellExemplar(64, 64, 5);
  MetricsOptions mo;
  mo.exemplarSize = 0;
  mo.spacings = {1};
  mo.samplesPerOrientation = 200;
  mo.exemplarSamples = 100;
  mo.periodic = true;
  SynthOptions o = smallOptions(32, true);
  o.iterations = {4, 3};
  std::vector<engine::LevelPlan> copyPlan = engine::schedule(o, {});
  ASSERT_TRUE(copyPlan.back().steps.back().solve.axisBlend);
  copyPlan.back().steps.back().solve.axisBlend = false;
  auto equalFraction = [&](const SynthResult& r) {
    nlohmann::json g = computeMetrics(toSamples(r.gray), {&ex.image, &ex.image, &ex.image}, mo)["gradient"];
    return (g["x"]["equal_fraction"].get<double>() + g["y"]["equal_fraction"].get<double>() +
            g["z"]["equal_fraction"].get<double>()) / 3;
  };
  auto [b1, b2] = atOneAndTwoThreads(ex, o);
  EXPECT_TRUE(b1.gray.data == b2.gray.data);
  const SynthResult copy = engine::Session({&ex, &ex, &ex}, o, {}, copyPlan).run();
  const double eDef = equalFraction(b1), eCopy = equalFraction(copy);
  std::printf("equal neighbours: repeats' blend %.4f, copy %.4f\n", eDef, eCopy);
  EXPECT_LT(eDef, eCopy);
}

// The average schedule at one level (useAverageSchedule(o, 1), what `--schedule average`
// runs for gravel) on gravel, a fine-grained exemplar:
// Kopf's average at one level gives slices without bars, so its oblique-slice spectrum,
// axis-aligned edge excess and gradient parity are below the multi-level `best`
// default's (docs/synthesis.md, "Quality of the average schedule"; measured at 32^3 and 64^3: oblique spectrum
// 0.25 against 0.38, parity 1.02 against 1.12), with the histogram kept and the same
// bytes at one and two threads.
TEST(SynthEngine, OneLevelAverageHasNoBarsOnGravel) {
  const std::optional<Exemplar> gravel = sharedExemplar("gravel");
  if (!gravel) GTEST_SKIP() << "exemplar not found: ../shared/data/exemplars/gravel.png";
  const Exemplar& ex = *gravel;
  SynthOptions def;
  def.size = 32;
  def.periodic = true;
  SynthOptions avg = def;
  useAverageSchedule(avg, 1);
  EXPECT_EQ(avg.solver, Solver::Average);
  EXPECT_EQ(avg.levels, 1);
  EXPECT_EQ(avg.size, 32);
  auto [a, b] = atOneAndTwoThreads(ex, avg);
  EXPECT_TRUE(a.gray.data == b.gray.data);
  // its energy falls at every iteration (7 records: the random start, 6 outputs)
  ASSERT_EQ(a.iterations.size(), 7u);
  for (std::size_t i = 1; i < a.iterations.size(); ++i)
    EXPECT_LT(a.iterations[i].energy, a.iterations[i - 1].energy) << "record " << i;
  const MetricsOptions mo = quickMetrics();
  nlohmann::json fa = computeMetrics(toSamples(a.gray), {&ex.image, &ex.image, &ex.image}, mo);
  nlohmann::json fd = computeMetrics(toSamples(synthesize(ex, def).gray), {&ex.image, &ex.image, &ex.image}, mo);
  const double oa = fa["spectrum"]["1"]["oblique"].get<double>(), od = fd["spectrum"]["1"]["oblique"].get<double>();
  const double pa = fa["gradient"]["parity_worst"].get<double>(), pd = fd["gradient"]["parity_worst"].get<double>();
  const double ea = fa["axis_aligned_edges"]["1"]["ratio"].get<double>(),
               ed = fd["axis_aligned_edges"]["1"]["ratio"].get<double>();
  std::printf("oblique spectrum s1 %.3f (default %.3f), parity %.3f (%.3f), axis-aligned edges s1 %.3f (%.3f)\n", oa,
              od, pa, pd, ea, ed);
  EXPECT_LT(oa, 0.8 * od);
  EXPECT_LT(pa, 1.06);
  EXPECT_LT(pa, pd - 0.04);
  EXPECT_LT(ea, ed);
  EXPECT_LT(ea, 1.0);
  expectExemplarHistogram(a, ex, def.exemplarSize);
}

// exemplarCorrelation on analytic images: l = sin(2 pi x / 16) + sin(2 pi y / 16) has the
// normalised autocorrelation (cos(2 pi lag / 16) + 1) / 2 along either axis: 0.5 at lag 4,
// 0 at lag 8; a constant image gives 1, white noise about 0.
TEST(SynthEngine, ExemplarCorrelationOfKnownImages) {
  Image2D waves(64, 64, 3), flat(32, 32, 1, 128), noise(64, 64, 1);
  for (int y = 0; y < 64; ++y)
    for (int x = 0; x < 64; ++x) {
      const double l = 128 + 60 * std::sin(2 * M_PI * x / 16) + 60 * std::sin(2 * M_PI * y / 16);
      for (int c = 0; c < 3; ++c) waves.at(x, y, c) = static_cast<std::uint8_t>(std::lround(l));
      noise.at(x, y, 0) = static_cast<std::uint8_t>(255 * uniform01(3, x, y));
    }
  EXPECT_NEAR(exemplarCorrelation(waves, 4), 0.5, 0.03);
  EXPECT_NEAR(exemplarCorrelation(waves, 8), 0.0, 0.03);
  EXPECT_NEAR(exemplarCorrelation(waves, 16), 1.0, 0.03);
  EXPECT_DOUBLE_EQ(exemplarCorrelation(flat, 4), 1.0);
  EXPECT_LT(std::abs(exemplarCorrelation(noise, 4)), 0.05);
  EXPECT_THROW(exemplarCorrelation(flat, 0), anatex::Error);
}

namespace {
// The average schedule with `levels` levels on a 32^3 periodic solid of `ex`, with the
// band transfer (its solid checked at 1 and 2 threads) and without, and their spectrum
// (axes, s1) and sharpness figures (the slices' fine contrast over the exemplar's: 1 as
// sharp, below 1 blur).
struct BandRun {
  SynthOptions options;  // with the band transfer
  SynthResult band, plain;
  double spectrumBand = 0, spectrumPlain = 0, sharpBand = 0, sharpPlain = 0;
};
BandRun runBandTransfer(const Exemplar& ex, int levels) {
  BandRun r;
  r.options.size = 32;
  r.options.periodic = true;
  useAverageSchedule(r.options, levels);
  EXPECT_TRUE(r.options.bandTransfer);
  SynthOptions plain = r.options;
  plain.bandTransfer = false;
  auto [a, b] = atOneAndTwoThreads(ex, r.options);
  EXPECT_TRUE(a.gray.data == b.gray.data);
  r.band = std::move(a);
  r.plain = synthesize(ex, plain);
  EXPECT_FALSE(r.band.gray.data == r.plain.gray.data);
  const MetricsOptions mo = quickMetrics();
  auto figures = [&](const SynthResult& s) { return computeMetrics(toSamples(s.gray), {&ex.image, &ex.image, &ex.image}, mo); };
  const nlohmann::json mBand = figures(r.band), mPlain = figures(r.plain);
  r.spectrumBand = mBand["spectrum"]["1"]["axes"].get<double>();
  r.spectrumPlain = mPlain["spectrum"]["1"]["axes"].get<double>();
  r.sharpBand = mBand["gradient"]["sharpness_mean"].get<double>();
  r.sharpPlain = mPlain["gradient"]["sharpness_mean"].get<double>();
  std::printf("%d level(s): spectrum axes s1 %.3f, without the band transfer %.3f; sharpness %.3f, without %.3f\n", levels,
              r.spectrumBand, r.spectrumPlain, r.sharpBand, r.sharpPlain);
  expectExemplarHistogram(r.band, ex, r.options.exemplarSize);
  return r;
}
}  // namespace

// The band transfer on the one-level average (gravel: structures inside a window): once,
// in the second-to-last iteration, after the structure has formed from the random start,
// and fitted by the last iteration. It brings the slices' fine contrast closer to the
// exemplar's and lowers the spectrum figure (docs/synthesis.md, "Quality of the average schedule": 64^3, seeds
// 1-3, s1 0.172 -> 0.147, sharpness 0.956 -> 0.965); the energy still falls at every
// record, and the solid is the same at 1 and 2 threads.
TEST(SynthEngine, BandTransferOnceSharpensTheOneLevelAverage) {
  const std::optional<Exemplar> gravel = sharedExemplar("gravel");
  if (!gravel) GTEST_SKIP() << "exemplar not found: ../shared/data/exemplars/gravel.png";
  const BandRun r = runBandTransfer(*gravel, 1);
  ASSERT_EQ(r.options.iterations, (std::vector<int>{6}));
  for (std::size_t i = 1; i < r.band.iterations.size(); ++i)
    EXPECT_LE(r.band.iterations[i].energy, r.band.iterations[i - 1].energy) << "record " << i;
  EXPECT_LT(r.spectrumBand, r.spectrumPlain);
  EXPECT_LT(std::abs(r.sharpBand - 1.0), std::abs(r.sharpPlain - 1.0));
}

// prepareExemplars: one prepared image per distinct exemplar, downsampled as synthesis
// does (preparedExemplar), null orientations left null.
TEST(SynthEngine, PrepareExemplarsOncePerDistinctExemplar) {
  Image2D a = blobExemplar(64, 6, 2), b = blobExemplar(32, 4, 3);
  const PreparedExemplars p = prepareExemplars({&a, nullptr, &a}, 32);
  EXPECT_EQ(p.index[0], p.index[2]);
  EXPECT_EQ(p.index[1], -1);
  const auto ptr = p.pointers();
  EXPECT_EQ(ptr[1], nullptr);
  EXPECT_EQ(ptr[0], ptr[2]);
  EXPECT_EQ(ptr[0]->width, 32);
  EXPECT_TRUE(ptr[0]->pixels == preparedExemplar(a, 32).pixels);
  const PreparedExemplars q = prepareExemplars({&a, &b, &a}, 32);
  EXPECT_NE(q.pointers()[0], q.pointers()[1]);
  EXPECT_TRUE(q.pointers()[1]->pixels == b.pixels);  // already 32 px: unchanged
}

// axisConsistency on analytic images: l = 128 + 30 sin(2 pi x / 16) + 90 sin(2 pi y / 4)
// varies about twelve times faster along rows (y) than along columns (x). With it on all
// three orientations, solid axis y is seen along the x slices' columns and the z slices'
// rows: the ratio is the analytic mean |difference| along y over that along x (each plus
// half a grey level), and axes x and z are seen along the same image direction twice
// (ratio 1). With the image transposed on z the contradiction moves to axis x (columns of
// the y and z slices); with z free, an image equal to its own transpose, or a flat image,
// there is none.
TEST(SynthEngine, AxisConsistencyOfKnownImages) {
  Image2D aniso(64, 64, 1), transposed(64, 64, 1), symmetric(64, 64, 1);
  auto l = [](int x, int y) { return 128 + 30 * std::sin(2 * M_PI * x / 16) + 90 * std::sin(2 * M_PI * y / 4); };
  double dx = 0, dy = 0;
  for (int y = 0; y < 64; ++y)
    for (int x = 0; x < 64; ++x) {
      aniso.at(x, y, 0) = static_cast<std::uint8_t>(std::lround(l(x, y)));
      transposed.at(y, x, 0) = aniso.at(x, y, 0);
      symmetric.at(x, y, 0) = static_cast<std::uint8_t>(std::lround(128 + 60 * std::sin(2 * M_PI * x / 8) * std::sin(2 * M_PI * y / 8)));
      if (x + 1 < 64) dx += std::abs(l(x + 1, y) - l(x, y)) / (63.0 * 64);
      if (y + 1 < 64) dy += std::abs(l(x, y + 1) - l(x, y)) / (63.0 * 64);
    }
  auto c = axisConsistency({&aniso, &aniso, &aniso});
  EXPECT_DOUBLE_EQ(c[0], 1.0);
  const double expect = (dy + 0.5) / (dx + 0.5);  // each plus half a grey level
  EXPECT_NEAR(c[1], expect, 0.05 * expect);
  EXPECT_GT(c[1], kInconsistentAxis);
  EXPECT_DOUBLE_EQ(c[2], 1.0);
  const auto moved = axisConsistency({&aniso, &aniso, &transposed});
  EXPECT_NEAR(moved[0], c[1], 1e-9);
  EXPECT_DOUBLE_EQ(moved[1], 1.0);
  EXPECT_DOUBLE_EQ(moved[2], 1.0);
  Image2D flat(64, 64, 1, 128);
  for (auto cc : {axisConsistency({&aniso, &aniso, nullptr}), axisConsistency({&symmetric, &symmetric, &symmetric}),
                  axisConsistency({&aniso, nullptr, nullptr}), axisConsistency({&flat, &flat, &flat})})
    for (int d = 0; d < 3; ++d) EXPECT_NEAR(cc[d], 1.0, 1e-9) << "axis " << d;
}

// The band transfer (SynthOptions::bandTransfer) on the average schedule's finer levels:
// without it the average keeps the blur of the interpolated start (docs/synthesis.md,
// "Quality of the average schedule": gravel 64^3, 3 levels, spectrum axes s1 0.71 without, 0.30 with), with it
// the finer level sharpens (the spectrum, and the slices' fine contrast against the
// exemplar's, gradient.sharpness_mean); deterministic across thread counts, periodic and
// bounded, histogram kept.
TEST(SynthEngine, BandTransferSharpensTheFinerLevelsOfTheAverage) {
  const std::optional<Exemplar> gravel = sharedExemplar("gravel");
  if (!gravel) GTEST_SKIP() << "exemplar not found: ../shared/data/exemplars/gravel.png";
  const Exemplar& ex = *gravel;
  const BandRun r = runBandTransfer(ex, 2);
  const SynthOptions& band = r.options;
  const SynthResult& a = r.band;
  EXPECT_EQ(band.iterations, (std::vector<int>{6, 8}));
  EXPECT_TRUE(band.symmetricFootprint);
  EXPECT_LT(r.spectrumBand, 0.7 * r.spectrumPlain);
  EXPECT_GT(r.sharpBand, 0.85);
  EXPECT_LT(std::abs(r.sharpBand - 1.0), std::abs(r.sharpPlain - 1.0));
  // Bounded (the bands' blur clamped at the border instead of wrapped): deterministic too.
  SynthOptions bounded = band;
  bounded.periodic = false;
  auto [c, d] = atOneAndTwoThreads(ex, bounded);
  EXPECT_TRUE(c.gray.data == d.gray.data);
  EXPECT_FALSE(c.gray.data == a.gray.data);
  expectExemplarHistogram(c, ex, bounded.exemplarSize);
}

// Gray exemplars saved as RGB (R = G = B everywhere; issue 20) are synthesised as one
// channel: the solid is the gray exemplar's, byte for byte, written as RGB. An exemplar
// with one coloured pixel stays RGB.
TEST(SynthEngine, GrayExemplarSavedAsRgbIsSynthesisedAsOneChannel) {
  Exemplar gray, rgb;
  gray.image = blobExemplar(48, 48, 1);
  rgb.image = Image2D(48, 48, 3);
  for (int y = 0; y < 48; ++y)
    for (int x = 0; x < 48; ++x)
      for (int c = 0; c < 3; ++c) rgb.image.at(x, y, c) = gray.image.at(x, y, 0);
  const SynthOptions o = smallOptions(32, true);
  const SynthResult g = synthesize(gray, o), r = synthesize(rgb, o);
  ASSERT_EQ(g.channels, 1);
  ASSERT_EQ(r.channels, 3);
  ASSERT_EQ(r.rgb.size(), g.gray.size());
  for (std::size_t v = 0; v < g.gray.size(); ++v)
    ASSERT_TRUE(r.rgb.data[v][0] == g.gray.data[v] && r.rgb.data[v][1] == g.gray.data[v] &&
                r.rgb.data[v][2] == g.gray.data[v])
        << "voxel " << v;
  EXPECT_EQ(r.pcaDims, g.pcaDims);
  Exemplar tinted = rgb;
  tinted.image.at(5, 7, 1) = static_cast<std::uint8_t>(tinted.image.at(5, 7, 1) ^ 1);
  const SynthResult t = synthesize(tinted, o);
  EXPECT_EQ(t.channels, 3);
  EXPECT_FALSE(t.rgb.data == r.rgb.data) << "an exemplar with colour must be synthesised in three channels";
}
