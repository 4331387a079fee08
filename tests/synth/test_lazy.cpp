// Lazy guided synthesis (issue 18, synth/lazy.h): the sparse dependency sets, texels that
// do not depend on the requests, and fibres that follow the frame at the texture's own
// scale, finer than the coordinates' voxels.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <tuple>
#include <set>
#include <vector>

#include "anatex/core/error.h"
#include "anatex/core/parallel.h"
#include "anatex/core/random.h"
#include "anatex/synth/exemplars.h"
#include "anatex/synth/guided_metrics.h"
#include "anatex/synth/lazy.h"
#include "anatex/synth/lazy_candidates.h"
#include "anatex/synth/neighbourhood.h"
#include "anatex/synth/sparse_mask.h"

using namespace anatex;

namespace {

std::set<std::array<int, 3>> toSet(const synth::SparseMask& m) {
  std::set<std::array<int, 3>> s;
  m.forEach([&](const Index3& t) { s.insert({t[0], t[1], t[2]}); });
  return s;
}

// A box of 1 mm voxels whose model frame is (du, dv): coordinates whose gradients are the frame.
struct ObliqueBox {
  CoordinateField field;
  Frames frames;
  ObliqueBox(const Vec3& du, const Vec3& dv, int n = 24) {
    Grid g;
    g.size = {n, n, n};
    g.origin = Vec3(-n / 2.0, -n / 2.0, -n / 2.0);
    field.x2u = Volume<Vec3f>(g, kUndefinedCoords);
    field.mask = MaskVolume(g, 0);
    field.part = MaskVolume(g, PartLabelMap);
    frames.du = Volume<Vec3f>(g, Vec3f{0, 0, 0});
    frames.dv = Volume<Vec3f>(g, Vec3f{0, 0, 0});
    frames.dtau = Volume<Vec3f>(g, Vec3f{0, 0, 0});
    const Vec3 dt = du.cross(dv);
    for (int k = 2; k < n - 2; ++k)
      for (int j = 2; j < n - 2; ++j)
        for (int i = 2; i < n - 2; ++i) {
          const Vec3 p = g.indexToWorld(i, j, k);
          const std::size_t v = g.linear(i, j, k);
          field.mask[v] = 1;
          field.x2u[v] = {static_cast<float>(0.5 + p.dot(du) / 80), static_cast<float>(0.5 + p.dot(dv) / 80),
                          static_cast<float>(std::min(1.0, std::abs(p.dot(dt)) / 10))};
          frames.du[v] = toVec3f(du);
          frames.dv[v] = toVec3f(dv);
          frames.dtau[v] = toVec3f(dt);
        }
  }
};

synth::GuidedMaterial fibres() {
  synth::GuidedMaterial mat;
  mat.along = synth::stripeExemplar(64, 8, {220, 220, 220}, 1);
  mat.across = synth::blobExemplar(64, 8, {220, 220, 220}, 2);
  return mat;
}

std::vector<Vec3> planePoints(const Vec3& centre, const Vec3& e1, const Vec3& e2, int n, double step) {
  std::vector<Vec3> p;
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) p.push_back(centre + (i - n / 2) * step * e1 + (j - n / 2) * step * e2);
  return p;
}

}  // namespace

TEST(SparseMask, DilationHalvingDifferenceAndUnionMatchBruteForce) {
  for (int B : {4, 5, 8}) {  // 5: the odd brick's texel-wise halving
    synth::SparseMask m(B);
    std::set<std::array<int, 3>> pts;
    for (int i = 0; i < 40; ++i) {
      Index3 t{int(uniformInt(40, 7, i, 0)) - 20, int(uniformInt(40, 7, i, 1)) - 20, int(uniformInt(40, 7, i, 2)) - 20};
      m.insert(t);
      pts.insert({t[0], t[1], t[2]});
    }
    EXPECT_EQ(toSet(m), pts);
    EXPECT_EQ(m.count(), static_cast<std::int64_t>(pts.size()));
    for (int r : {1, 3}) {
      std::set<std::array<int, 3>> want;
      for (const auto& p : pts)
        for (int dz = -r; dz <= r; ++dz)
          for (int dy = -r; dy <= r; ++dy)
            for (int dx = -r; dx <= r; ++dx) want.insert({p[0] + dx, p[1] + dy, p[2] + dz});
      EXPECT_EQ(toSet(m.dilated(r)), want) << "B " << B << " r " << r;
    }
    std::set<std::array<int, 3>> half;
    for (const auto& p : pts)
      half.insert({synth::floorDiv(p[0], 2), synth::floorDiv(p[1], 2), synth::floorDiv(p[2], 2)});
    EXPECT_EQ(toSet(m.halved()), half);
    synth::SparseMask d = m.dilated(1).minus(m);
    std::set<std::array<int, 3>> diff;
    for (const auto& p : toSet(m.dilated(1)))
      if (!pts.count(p)) diff.insert(p);
    EXPECT_EQ(toSet(d), diff);
    synth::SparseMask u = d;
    u.unite(m);
    EXPECT_EQ(toSet(u), toSet(m.dilated(1)));
  }
  EXPECT_THROW(synth::SparseMask(1), Error);
}

TEST(LazySynthesis, SameTexelsWhateverTheRequests) {
  // an oblique frame, plane A then B or B then A, 1 or 2 threads, bricks of 4 or 8: the
  // texels of plane A have the same bytes; also when the cache drops what it may; with
  // each plane chosen alone and with 3-D candidates (the planes chosen together)
  const double s = std::sqrt(0.5);
  ObliqueBox box(Vec3(s, s, 0), Vec3(0, 0, 1));
  const std::vector<Vec3> a = planePoints(Vec3(0.3, -0.2, 0.1), Vec3(s, s, 0), Vec3(0, 0, 1), 40, 0.37);
  const std::vector<Vec3> b = planePoints(Vec3(1.0, 0.5, 0), Vec3(1, 0, 0), Vec3(0, s, s), 40, 0.41);
  for (int c3 : {0, 2}) {
  SCOPED_TRACE(c3);
  auto run = [&](bool aFirst, int threads, int brick, double cacheMb = 256) {
    setThreadCount(threads);
    synth::LazyOptions o;
    o.pixelMm = 0.5;
    o.levels = 3;
    o.brick = brick;
    o.cacheMb = cacheMb;
    o.seed = 5;
    o.candidates3d = c3;
    synth::LazySynthesizer lazy(box.field, box.frames, nullptr, fibres(), o);
    if (!aFirst) lazy.colours(b);
    std::vector<RGB8> ca = lazy.colours(a);
    if (aFirst) lazy.colours(b);
    std::vector<RGB8> again = lazy.colours(a);  // cached: the same
    EXPECT_EQ(0, std::memcmp(ca.data(), again.data(), ca.size() * sizeof(RGB8)));
    if (cacheMb == 0) EXPECT_GT(lazy.stats().releases, 0);
    EXPECT_EQ(lazy.stats().candidates3d, c3);
    setThreadCount(0);
    return ca;
  };
  const std::vector<RGB8> ref = run(true, 1, 8);
  std::set<int> values;
  for (const RGB8& c : ref) values.insert(c[0]);
  EXPECT_GT(values.size(), 20u) << "the plane should show texture, not a flat colour";
  // the last: the intermediate passes dropped after every tile of 16^3 bricks of 4^3
  // texels (plane A spans several), and recomputed where needed
  for (auto [aFirst, threads, brick, cache] :
       {std::tuple{false, 1, 8, 256.0}, std::tuple{true, 2, 8, 256.0}, std::tuple{false, 2, 4, 256.0},
        std::tuple{true, 2, 4, 0.0}}) {
    const std::vector<RGB8> other = run(aFirst, threads, brick, cache);
    ASSERT_EQ(other.size(), ref.size());
    EXPECT_EQ(0, std::memcmp(other.data(), ref.data(), ref.size() * sizeof(RGB8)))
        << "A first " << aFirst << ", " << threads << " threads, brick " << brick << ", cache " << cache << " MB";
  }
  }
}

TEST(LazySynthesis, OnlyTheDependencyConeIsComputed) {
  // one plane's texels: the work grows with the plane, not with the structure's volume
  ObliqueBox box(Vec3(1, 0, 0), Vec3(0, 1, 0), 40);
  synth::LazyOptions o;
  o.pixelMm = 0.25;  // 160^3 = 4.1 M texels over the box at the finest level
  o.levels = 3;
  synth::LazySynthesizer lazy(box.field, box.frames, nullptr, fibres(), o);
  lazy.colours(planePoints(Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0), 64, 0.25));
  const synth::LazyStats st = lazy.stats();
  ASSERT_GE(st.levels, 2);  // 64 px exemplars: the coarsest level keeps 4 N = 20 px
  const double finest = static_cast<double>(st.texels[st.levels - 1]);
  // 64^2 points, 2 texels deep, dilated by r = 3 per pass (2 passes) and pass 0: about
  // (64 + 12)^2 x (2 + 12) + ... texels, far below the box's 4.1 M
  EXPECT_GT(finest, 64.0 * 64 * 2);
  EXPECT_LT(finest, 0.1 * 160.0 * 160 * 160);
  EXPECT_GT(st.cacheBytes, 0u);
}

TEST(LazySynthesis, AFootprintSamplesItsMipLevelAndComputesNothingFiner) {
  // points that each stand for 2^k texels of the finest level take level L-1-k's texels,
  // the texture minified: the finer levels are not computed, the colours are those the
  // finer levels are made from (whatever was asked for before), and the stripes (period
  // 2 mm) fade to their mean where a point stands for 1 mm
  ObliqueBox box(Vec3(1, 0, 0), Vec3(0, 1, 0), 40);
  synth::GuidedMaterial mat;
  mat.along = synth::stripeExemplar(128, 8, {220, 220, 220}, 1);
  mat.across = synth::blobExemplar(128, 8, {220, 220, 220}, 2);
  synth::LazyOptions o;
  o.pixelMm = 0.25;
  o.levels = 3;
  o.seed = 4;
  const std::vector<Vec3> plane = planePoints(Vec3(0.1, -0.3, 0.2), Vec3(0, 0.6, 0.8), Vec3(1, 0, 0), 32, 0.5);
  synth::LazySynthesizer fresh(box.field, box.frames, nullptr, mat, o);
  const int L = fresh.stats().levels;
  ASSERT_EQ(L, 3);
  EXPECT_EQ(fresh.levelFor(0), 2);
  EXPECT_EQ(fresh.levelFor(0.49), 2);
  EXPECT_EQ(fresh.levelFor(0.5), 1);
  EXPECT_EQ(fresh.levelFor(1.0), 0);
  EXPECT_EQ(fresh.levelFor(1e6), 0);
  EXPECT_THROW(fresh.colours(plane, -1.0), Error);
  const std::vector<RGB8> half = fresh.colours(plane, 0.5);
  const synth::LazyStats st = fresh.stats();
  EXPECT_GT(st.texels[1], 0);
  EXPECT_EQ(st.texels[2], 0) << "the finest level is not needed for 0.5 mm points";
  // after a request of the finest level (which computes level 1 too), the same bytes
  synth::LazySynthesizer used(box.field, box.frames, nullptr, mat, o);
  const std::vector<RGB8> finest = used.colours(plane);
  EXPECT_EQ(0, std::memcmp(used.colours(plane, 0.4).data(), finest.data(), finest.size() * sizeof(RGB8)))
      << "a footprint under 2 texels is the finest level";
  const std::vector<RGB8> halfAfter = used.colours(plane, 0.5);
  EXPECT_EQ(0, std::memcmp(halfAfter.data(), half.data(), half.size() * sizeof(RGB8)));
  auto meanSd = [](const std::vector<RGB8>& c) {
    double s = 0, s2 = 0;
    for (const RGB8& x : c) s += x[0], s2 += double(x[0]) * x[0];
    const double m = s / c.size();
    return std::pair<double, double>(m, std::sqrt(std::max(0.0, s2 / c.size() - m * m)));
  };
  const auto [m0, sd0] = meanSd(finest);
  const auto [m2, sd2] = meanSd(fresh.colours(plane, 1.0));
  std::printf("stripes: finest mean %.1f sd %.1f; at 1 mm points (level 0) mean %.1f sd %.1f\n", m0, sd0, m2, sd2);
  EXPECT_GT(sd0, 20);
  EXPECT_LT(sd2, 0.6 * sd0);
  EXPECT_NEAR(m2, m0, 15);
}

TEST(LazySynthesis, TrimWithoutTheFinalPassesKeepsLittleAndTheSameBytes) {
  // what anatex run does between images: trim() keeps the levels' final passes (the
  // finest's for the VDB export); trim(false), when no export reads them, the coarsest
  // level's alone; the same points come back with the same bytes (recomputed)
  ObliqueBox box(Vec3(1, 0, 0), Vec3(0, 1, 0), 32);
  synth::LazyOptions o;
  o.pixelMm = 0.25;
  o.levels = 3;
  const std::vector<Vec3> a = planePoints(Vec3(0.2, 0.1, -0.3), Vec3(1, 0, 0), Vec3(0, 0.8, 0.6), 48, 0.25);
  synth::LazySynthesizer lazy(box.field, box.frames, nullptr, fibres(), o);
  const std::vector<RGB8> first = lazy.colours(a);
  const std::size_t full = lazy.stats().cacheBytes;
  lazy.trim();
  const std::size_t kept = lazy.stats().cacheBytes;
  std::size_t texels = 0;
  lazy.forEachTexel([&](const Index3&, const RGB8&) { ++texels; });
  EXPECT_GE(texels, a.size());
  EXPECT_LT(kept, full);
  lazy.trim(false);
  const std::size_t little = lazy.stats().cacheBytes;
  texels = 0;
  lazy.forEachTexel([&](const Index3&, const RGB8&) { ++texels; });
  EXPECT_EQ(texels, 0u);
  std::printf("cache after trim(): %.2f MB, after trim(false): %.2f MB\n", kept / 1048576.0, little / 1048576.0);
  EXPECT_LT(little, kept / 2);  // the coarsest level stays (here 40 % of it)
  const std::vector<RGB8> again = lazy.colours(a);
  EXPECT_EQ(0, std::memcmp(again.data(), first.data(), first.size() * sizeof(RGB8)));
}

TEST(LazySynthesis, FibresFollowAnObliqueFrameFinerThanTheVoxels) {
  // 1 mm voxels, texels of 0.5 mm: the texture sampled on a 0.5 mm grid follows a du
  // off every grid axis and plane; with acrossWeight 0.3 the fibres are more continuous
  const Vec3 du = Vec3(1, 1, 1).normalized(), dv = Vec3(1, -1, 0).normalized();
  ObliqueBox box(du, dv);
  auto figures = [&](synth::Orient orient, double acrossWeight, bool alongOnly = false) {
    synth::LazyOptions o;
    o.pixelMm = 0.5;
    o.levels = 3;
    o.orient = orient;
    o.acrossWeight = acrossWeight;
    synth::GuidedMaterial mat = fibres();
    if (alongOnly) mat.across.reset();  // the stripes in the cross-section plane too
    synth::LazySynthesizer lazy(box.field, box.frames, nullptr, mat, o);
    Grid g;
    g.size = {32, 32, 32};
    g.spacing = Vec3(0.5, 0.5, 0.5);
    g.origin = Vec3(-8, -8, -8);
    std::vector<Vec3> pts;
    for (std::size_t n = 0; n < g.voxelCount(); ++n) {
      auto [i, j, k] = g.unlinear(n);
      pts.push_back(g.indexToWorld(i, j, k));
    }
    const std::vector<RGB8> c = lazy.colours(pts);
    Volume<RGB8> tex(g, RGB8{0, 0, 0});
    for (std::size_t n = 0; n < g.voxelCount(); ++n) tex[n] = c[n];
    MaskVolume mask(g, 1);
    Volume<Vec3f> vdu(g, toVec3f(du)), vdv(g, toVec3f(dv));
    return synth::frameOrientation(tex, mask, vdu, vdv);
  };
  const synth::FrameOrientation full = figures(synth::Orient::Full, 1), none = figures(synth::Orient::None, 1);
  // stripes on all three planes: the cross-section plane's run across du, along e_v
  const synth::FrameOrientation equal = figures(synth::Orient::Full, 1, true),
                                lighter = figures(synth::Orient::Full, 0.3, true);
  auto continuity = [](const synth::FrameOrientation& f) { return f.alongDifference / f.acrossDifference; };
  std::printf("lazy fibres, oblique frame: full %.1f deg, none %.1f deg; stripes everywhere, continuity %.2f, with "
              "across weight 0.3 %.2f (%.1f deg)\n",
              full.fibre.medianDegrees, none.fibre.medianDegrees, continuity(equal), continuity(lighter),
              lighter.fibre.medianDegrees);
  EXPECT_LT(full.fibre.medianDegrees, 15.0);
  EXPECT_GT(none.fibre.medianDegrees, 30.0);
  // a lighter cross-section plane in the texels' mean: fibres more continuous along du
  EXPECT_LT(continuity(lighter), 0.85 * continuity(equal));
  EXPECT_LT(lighter.fibre.medianDegrees, 15.0);
}

TEST(LazySynthesis, BadOptionsNameTheFlag) {
  ObliqueBox box(Vec3(1, 0, 0), Vec3(0, 1, 0), 12);
  synth::LazyOptions o;
  o.pixelMm = 0;
  try {
    synth::LazySynthesizer lazy(box.field, box.frames, nullptr, fibres(), o);
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("--pixel-mm"), std::string::npos) << e.what();
  }
  o = {};
  o.taps = 4;
  EXPECT_THROW(synth::LazySynthesizer(box.field, box.frames, nullptr, fibres(), o), Error);
}

namespace {

// Gray exemplars v[(cx f(x) + cy f(y)) mod 7] of random levels v: with (cx, cy) = (2, 3),
// (1, 3) and (1, 2) for planes 0, 1 and 2, the slices of the solid
// v[(f(x) + 2 f(y) + 3 f(z)) mod 7] (plane 0 spans y and z, plane 1 x and z, plane 2 x and
// y), so that triples of pixels agree exactly where the planes cross (f(x) = x, or
// floor(x / 2) for the 2x finer level). The coefficients differ so that no plane's axes
// can be swapped unnoticed.
synth::FloatImage slicePattern(int size, bool doubled, int cx, int cy) {
  const float v[7] = {10, 200, 60, 140, 250, 30, 110};
  synth::FloatImage im(size, size, 1);
  for (int y = 0; y < size; ++y)
    for (int x = 0; x < size; ++x) {
      const int fx = doubled ? x / 2 : x, fy = doubled ? y / 2 : y;
      im.at(x, y, 0) = v[(cx * fx + cy * fy) % 7];
    }
  return im;
}

double lumaStdDev(const Volume<RGB8>& v) {
  double s = 0, s2 = 0;
  for (const RGB8& c : v.data) {
    const double l = (c[0] + c[1] + c[2]) / 3.0;
    s += l;
    s2 += l * l;
  }
  const double n = static_cast<double>(v.data.size()), m = s / n;
  return std::sqrt(std::max(0.0, s2 / n - m * m));
}

}  // namespace

TEST(LazyCandidates3D, TriplesAgreeWhereTheExemplarsSlicesOfASolid) {
  // Dong et al. 2008's 3-D candidates on exemplars that are the slices of a solid: every
  // anchor's best triples score 0 (their lines agree exactly), searched on the 70 px
  // level and inherited on the 140 px one (over kExactCandidateAnchors anchors; away from
  // its border, where parents are clamped into the coarse level's anchors); a triple
  // of arbitrary pixels does not
  synth::ExemplarLevelOptions eo;
  eo.taps = 5;
  eo.pcaMaxDims = 8;
  eo.coherenceK = 0;
  eo.buildIndex = false;
  const int coef[3][2] = {{2, 3}, {1, 3}, {1, 2}};
  std::vector<synth::ExemplarLevel> coarse, fine;
  for (const auto& c : coef) {
    coarse.push_back(synth::buildExemplarLevel(slicePattern(70, false, c[0], c[1]), eo));
    fine.push_back(synth::buildExemplarLevel(slicePattern(140, true, c[0], c[1]), eo));
  }
  ASSERT_GT(fine[0].anchorPixel.size(), std::size_t(synth::detail::kExactCandidateAnchors));
  const std::array<const synth::ExemplarLevel*, 3> C{&coarse[0], &coarse[1], &coarse[2]},
      F{&fine[0], &fine[1], &fine[2]};
  const synth::detail::Candidates3D tc = synth::detail::buildCandidates3D(C, 2, 6, nullptr, nullptr);
  const synth::detail::Candidates3D tf = synth::detail::buildCandidates3D(F, 2, 6, &tc, &C);
  for (const auto& [E, T] : {std::pair{&C, &tc}, std::pair{&F, &tf}}) {
    const int n = static_cast<int>((*E)[0]->anchorPixel.size());
    float worst = 0;
    for (int role = 0; role < 3; ++role)
      for (int id = 0; id < n; id += 7) {
        // (a parent beyond the coarse level's anchors is clamped: not exact at the border)
        const int x = (*E)[0]->anchorX(id), y = (*E)[0]->anchorY(id), w = (*E)[0]->image.width;
        if (std::min({x, y, w - 1 - x, w - 1 - y}) < 8) continue;
        const int* t = T->triple(role, id, 0);
        const int p0 = role == 0 ? id : t[0], p1 = role == 1 ? id : (role == 0 ? t[0] : t[1]),
                  p2 = role == 2 ? id : t[1];
        worst = std::max(worst, synth::detail::tripleScore(*E, p0, p1, p2));
      }
    EXPECT_LT(worst, 1e-3f) << (T == &tc ? "searched" : "inherited");
    EXPECT_GT(synth::detail::tripleScore(*E, 0, 1, 2), 1000.f);
  }
}

TEST(LazyCandidates3D, ChosenForIsotropicExemplarsAndKeepTheirContrast) {
  // the default (-1) takes 3-D candidates for round blobs and not for stripes (no solid has
  // stripes along image x in all three planes); a lazy cube of blobs keeps more of the
  // exemplar's contrast with them than with each plane chosen alone (the planes' mean of
  // three unrelated pixels is grayer)
  const Image2D blobs = synth::blobExemplar(96, 9, {200, 120, 130}, 3);
  EXPECT_LT(synth::detail::exemplarAnisotropy(synth::toFloat(blobs)), 0.25);
  EXPECT_GT(synth::detail::exemplarAnisotropy(synth::toFloat(synth::stripeExemplar(64, 8, {220, 220, 220}, 1))), 0.9);
  synth::GuidedMaterial mat;
  mat.along = blobs;
  synth::LazyOptions o;
  o.pixelMm = 1;
  o.colourTransfer = false;
  const double together = lumaStdDev(synth::lazyCube(mat, 32, o));
  o.candidates3d = 0;
  const double alone = lumaStdDev(synth::lazyCube(mat, 32, o));
  double s = 0, s2 = 0;
  const std::size_t n = std::size_t(blobs.width) * blobs.height;
  for (std::size_t p = 0; p < n; ++p) {
    const double l = (blobs.pixels[3 * p] + blobs.pixels[3 * p + 1] + blobs.pixels[3 * p + 2]) / 3.0;
    s += l;
    s2 += l * l;
  }
  const double exemplar = std::sqrt(s2 / n - (s / n) * (s / n));
  std::printf("blobs' luminance deviation: exemplar %.1f, lazy cube with 3-D candidates %.1f, planes alone %.1f\n",
              exemplar, together, alone);
  EXPECT_GT(together, alone * 1.05);
  EXPECT_GT(together, 0.9 * exemplar);
}
