// Lazy guided solid synthesis (synth/lazy.h): the guidance sampled anywhere, the exemplar
// pyramids, and the per-level, per-pass texel cache evaluated in dependency cones.
#include "anatex/synth/lazy.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <map>
#include <optional>
#include <unordered_map>

#include <Eigen/Geometry>

#include "anatex/core/error.h"
#include "anatex/core/parallel.h"
#include "anatex/core/random.h"
#include "anatex/synth/colour_transfer.h"
#include "anatex/synth/neighbourhood.h"
#include "anatex/synth/sparse_mask.h"
#include "anatex/synth/lazy_candidates.h"

namespace anatex::synth {

namespace {

// A texel: per plane a, its exemplar pixel (x, y), 10 bits each at bit 20 a; the plane
// whose colour it shows at bit 60. 8 bytes (exemplars up to 1024 px a side).
struct State {
  std::uint64_t bits = 0;
  int x(int a) const { return static_cast<int>((bits >> (20 * a)) & 1023u); }
  int y(int a) const { return static_cast<int>((bits >> (20 * a + 10)) & 1023u); }
  int best() const { return static_cast<int>((bits >> 60) & 3u); }
  void set(int a, int px, int py) {
    bits &= ~(std::uint64_t(0xfffff) << (20 * a));
    bits |= (std::uint64_t(px) | (std::uint64_t(py) << 10)) << (20 * a);
  }
  void setBest(int b) { bits = (bits & ~(std::uint64_t(3) << 60)) | (std::uint64_t(b) << 60); }
};
constexpr int kMaxExemplarSide = kLazyMaxExemplarSide;
constexpr std::int64_t kExactCoherenceAnchors = 128 * 128;
constexpr int kPcaSample = 16384;
constexpr int kCandidateSearch = 6;  // nearest lines per crossing searched for the 3-D candidates
constexpr int kTopM = 2;             // with 3-D candidates: each plane's nearest candidates expanded to triples
constexpr int kDefaultCandidates3d = 2;  // triples per pixel and plane, where they are used by default
constexpr double kIsotropicBelow = 0.25;  // exemplarAnisotropy under which they are
constexpr int kInitBlock = 16;       // level 0's coherent start: blocks of this many texels a side
constexpr int kTileBricks = 16;  // a request's tiles: 16^3 finest bricks  // anchors the PCA of a level is fitted on

struct BrickKeyHash {
  std::size_t operator()(const BrickKey& k) const {
    return static_cast<std::size_t>(hashKeys(0x6c617a79, std::uint32_t(k.x), std::uint32_t(k.y), std::uint32_t(k.z)));
  }
};

struct Layer {  // one (level, pass)
  SparseMask computed;
  std::unordered_map<BrickKey, std::vector<State>, BrickKeyHash> bricks;
  explicit Layer(int B) : computed(B) {}
};

constexpr std::uint64_t kTagStart = 0x7374617274, kTagRandom = 0x72616e64;

}  // namespace

struct LazySynthesizer::Impl {
  LazyOptions o;
  LazyGuidance guidance;
  int L = 0, C = 0, outC = 3, N = 5, half = 2, r = 3;
  bool gray = false;
  float threshold = 0.25f;
  std::vector<std::vector<ExemplarLevel>> ex;  // distinct exemplar -> level
  // per exemplar and level, the PCA basis transposed (d x D, column-major): the projection
  // as D column updates of d floats, which vectorise better than Pca::project's d dot
  // products of length D (that kernel was 8 % of bench_lazy)
  std::vector<std::vector<Eigen::MatrixXf>> basisT;
  std::array<int, 3> of{0, 0, 0};              // plane -> distinct exemplar
  std::vector<detail::Candidates3D> cand3;     // level -> 3-D candidates (candidates3d > 0)
  std::vector<std::vector<Layer>> layers;      // level -> pass
  std::vector<int> passCount;
  LazyStats st;

  Impl(const CoordinateField& field, const Frames& frames, const Volume<float>* transition, const GuidedMaterial& mat,
       const LazyOptions& opt, const Progress& progress)
      : o(opt), guidance(field, frames, mat.transition ? transition : nullptr, opt.orient) {
    o.validate();
    if (mat.along.pixels.empty()) fail("--exemplar: empty exemplar");
    if (mat.transition && !transition) fail("--material: transition images need the coordinates' transition field");
    threshold = mat.transitionThreshold;
    N = o.taps;
    half = N / 2;
    // the taps' reach: N/2 along the world axes (Orient::None), else up to N/2 sqrt 2 (a
    // frame turned by 45 degrees in the plane); a smaller cone computes fewer texels, the
    // same values
    r = o.orient == Orient::None ? half : static_cast<int>(std::lround(half * std::sqrt(2.0)));
    // the exemplars: along, across and sheet recoloured to along (section 5.4)
    std::vector<Image2D> images{mat.along};
    of = {0, 0, 0};
    if (mat.across) {
      images.push_back(o.colourTransfer ? transferColours(*mat.across, mat.along) : *mat.across);
      of[0] = 1;
    }
    if (mat.sheet) {
      images.push_back(o.colourTransfer ? transferColours(*mat.sheet, mat.along) : *mat.sheet);
      of[2] = static_cast<int>(images.size()) - 1;
    }
    // gray exemplars saved as RGB are synthesised as one channel (as the dense engine)
    gray = true;
    for (const Image2D& im : images) {
      if (im.channels < 3) continue;  // gray (and gray + alpha)
      for (std::size_t p = 0; p < std::size_t(im.width) * im.height && gray; ++p) {
        const std::uint8_t* px = &im.pixels[p * im.channels];
        gray = px[0] == px[1] && px[1] == px[2];
      }
    }
    std::vector<FloatImage> finest;
    for (const Image2D& im : images) {
      FloatImage f = toFloat(im);
      if (gray && f.channels == 3) {
        FloatImage g1(f.width, f.height, 1);
        for (int y = 0; y < f.height; ++y)
          for (int x = 0; x < f.width; ++x) g1.at(x, y, 0) = f.at(x, y, 0);
        f = std::move(g1);
      }
      if (!finest.empty() && f.channels != finest[0].channels)
        fail("--exemplar: gray and colour exemplars cannot be mixed in one material");
      if (o.maxExemplarSize) f = downsampleToMaxSide(f, o.maxExemplarSize);
      if (f.width > kMaxExemplarSide || f.height > kMaxExemplarSide)
        fail("--exemplar: {}x{} px; the lazy engine takes up to {} px a side (--exemplar-size, or a larger pixel_mm "
             "on a smaller image)", f.width, f.height, kMaxExemplarSide);
      finest.push_back(std::move(f));
    }
    C = finest[0].channels;
    outC = 3;
    // levels: as asked, but the coarsest exemplar level keeps at least 4 N pixels a side
    int minSide = std::numeric_limits<int>::max();
    for (const FloatImage& f : finest) minSide = std::min({minSide, f.width, f.height});
    if (minSide < 2 * N) fail("--exemplar: {} px is smaller than two {}-tap neighbourhoods", minSide, N);
    L = 1;
    while (L < o.levels && (minSide >> L) >= 4 * N) ++L;
    ExemplarLevelOptions eo;
    eo.taps = N;
    eo.pcaVariance = 1.0;
    eo.pcaMaxDims = o.pcaDims;
    eo.coherenceK = o.coherence;
    eo.coherenceSeparation = std::max(2, half);
    eo.coherenceDims = std::min(12, o.pcaDims);
    eo.buildIndex = o.coherence > 0;
    eo.pcaSample = kPcaSample;
    std::optional<FloatImage> trFinest;
    if (mat.transition) {
      if (mat.transition->width != mat.along.width || mat.transition->height != mat.along.height)
        fail("--material: the transition image is {}x{} but its exemplar is {}x{}", mat.transition->width,
             mat.transition->height, mat.along.width, mat.along.height);
      trFinest = o.maxExemplarSize ? downsampleToMaxSide(*mat.transition, o.maxExemplarSize) : *mat.transition;
    }
    ex.resize(finest.size());
    basisT.resize(finest.size());
    for (std::size_t e = 0; e < finest.size(); ++e) {
      progress.update("lazy exemplars", double(e) / finest.size());
      std::vector<FloatImage> pyr(L), tr(trFinest ? L : 0);
      pyr[L - 1] = finest[e];
      for (int l = L - 2; l >= 0; --l) pyr[l] = pyramidDown(pyr[l + 1]);
      if (trFinest) {
        if (trFinest->width != finest[e].width || trFinest->height != finest[e].height)
          fail("--material: the transition image and the across/sheet exemplars must have one size");
        tr[L - 1] = *trFinest;
        for (int l = L - 2; l >= 0; --l) tr[l] = pyramidDown(tr[l + 1]);
      }
      for (int l = 0; l < L; ++l) {
        // k-coherence sets by nearest neighbours up to kExactCoherenceAnchors anchors
        // (a 128 x 128 level); above, from the coarser level's: the partners of pixel p
        // are 2 q + (p mod 2) for the partners q of p / 2 (seconds less at 256 and 512 px)
        const std::int64_t anchors = std::int64_t(pyr[l].width - N + 1) * (pyr[l].height - N + 1);
        const bool inherit = l > 0 && o.coherence > 0 && anchors > kExactCoherenceAnchors;
        ExemplarLevelOptions lo = eo;
        if (inherit) {
          lo.coherenceK = 0;
          lo.buildIndex = false;
        }
        ex[e].push_back(buildExemplarLevel(pyr[l], lo));
        basisT[e].push_back(ex[e].back().pca.basis.transpose());
        if (inherit) inheritCoherence(ex[e][l - 1], ex[e][l]);
        if (trFinest) ex[e].back().transition = tr[l].v;
        st.exemplarBytes += ex[e].back().image.v.size() * 4 + ex[e].back().projected.size() * 4 +
                            ex[e].back().coherence.size() * 4 + ex[e].back().anchorPixel.size() * 12;
      }
    }
    // 3-D candidates (LazyOptions::candidates3d): by default where the planes can agree, on
    // exemplars without a dominant direction
    st.anisotropy = 0;
    for (const FloatImage& f : finest) st.anisotropy = std::max(st.anisotropy, detail::exemplarAnisotropy(f));
    if (o.candidates3d < 0) o.candidates3d = st.anisotropy < kIsotropicBelow ? kDefaultCandidates3d : 0;
    st.candidates3d = o.candidates3d;
    if (o.candidates3d > 0) {
      cand3.resize(L);
      for (int l = 0; l < L; ++l) {
        const std::array<const ExemplarLevel*, 3> E{&ex[of[0]][l], &ex[of[1]][l], &ex[of[2]][l]};
        std::array<const ExemplarLevel*, 3> Ec{};
        if (l > 0) Ec = {&ex[of[0]][l - 1], &ex[of[1]][l - 1], &ex[of[2]][l - 1]};
        cand3[l] = detail::buildCandidates3D(E, o.candidates3d, kCandidateSearch, l > 0 ? &cand3[l - 1] : nullptr,
                                             l > 0 ? &Ec : nullptr);
        st.exemplarBytes += cand3[l].bytes();
      }
    }
    progress.update("lazy exemplars", 1);
    passCount.resize(L);
    layers.resize(L);
    for (int l = 0; l < L; ++l) {
      const int finest = o.finestPasses >= 0 ? o.finestPasses : (L >= 3 ? 1 : 2);
      passCount[l] = l == 0 ? o.coarsePasses : (l == L - 1 ? finest : o.passes);
      for (int k = 0; k <= passCount[l]; ++k) layers[l].emplace_back(o.brick);
    }
    st.texels.assign(L, 0);
    st.levels = L;
    st.exemplarSize = {finest[0].width, finest[0].height};
  }

  static void inheritCoherence(const ExemplarLevel& coarse, ExemplarLevel& fine) {
    const int K = coarse.coherenceK, n = static_cast<int>(fine.anchorPixel.size());
    fine.coherenceK = K;
    fine.coherence.assign(std::size_t(n) * K, 0);
    parallelFor(n, [&](std::int64_t id) {
      const int x = fine.anchorX(static_cast<int>(id)), y = fine.anchorY(static_cast<int>(id));
      const int c = coarse.anchorAt(x / 2, y / 2);
      for (int k = 0; k < K; ++k) {
        int q = -1;
        if (c >= 0) {
          const int p = coarse.coherence[std::size_t(c) * K + k];
          q = fine.anchorAt(2 * coarse.anchorX(p) + (x & 1), 2 * coarse.anchorY(p) + (y & 1));
        }
        fine.coherence[std::size_t(id) * K + k] = q >= 0 ? q : static_cast<int>(id);
      }
    });
  }

  double spacing(int l) const { return o.pixelMm * double(1 << (L - 1 - l)); }

  const State& state(int l, int k, const Index3& t) const {
    const int B = o.brick;
    const BrickKey key{floorDiv(t[0], B), floorDiv(t[1], B), floorDiv(t[2], B)};
    const auto& br = layers[l][k].bricks.at(key);
    return br[(std::size_t(t[2] - key.z * B) * B + (t[1] - key.y * B)) * B + (t[0] - key.x * B)];
  }

  const float* colourOf(int l, const State& s) const {
    const int b = s.best();
    return ex[of[b]][l].image.pixel(s.x(b), s.y(b));
  }

  // A texel's colour (LazyOptions::averagePlanes): the mean of its planes' exemplar
  // pixels, or the closest plane's pixel.
  void colourInto(int l, const State& s, float* out) const {
    if (!o.averagePlanes) {
      const float* c = colourOf(l, s);
      for (int ch = 0; ch < C; ++ch) out[ch] = c[ch];
      return;
    }
    const float* c0 = ex[of[0]][l].image.pixel(s.x(0), s.y(0));
    const float* c1 = ex[of[1]][l].image.pixel(s.x(1), s.y(1));
    const float* c2 = ex[of[2]][l].image.pixel(s.x(2), s.y(2));
    const float w0 = static_cast<float>(o.acrossWeight), inv = 1.f / (w0 + 2.f);
    for (int ch = 0; ch < C; ++ch) out[ch] = (w0 * c0[ch] + c1[ch] + c2[ch]) * inv;
  }

  // The squared distance in PCA space between a projected neighbourhood and anchor id's, in
  // four partial sums (one running sum waits on its own add at every component).
  static float distance(const ExemplarLevel& E, const float* proj, int D, int id) {
    const float* pr = &E.projected(id, 0);
    float s4[4] = {0, 0, 0, 0};
    int c = 0;
    for (; c + 4 <= D; c += 4)
      for (int u = 0; u < 4; ++u) {
        const float df = proj[c + u] - pr[c + u];
        s4[u] += df * df;
      }
    for (; c < D; ++c) {
      const float df = proj[c] - pr[c];
      s4[0] += df * df;
    }
    return (s4[0] + s4[1]) + (s4[2] + s4[3]);
  }

  // A valid anchor nearest to (x, y) (clamped into the anchors' range).
  static std::pair<int, int> clampAnchor(const ExemplarLevel& E, int x, int y) {
    const int lo = E.half, hiX = E.image.width - 1 - (E.taps - 1 - E.half),
              hiY = E.image.height - 1 - (E.taps - 1 - E.half);
    return {std::clamp(x, lo, hiX), std::clamp(y, lo, hiY)};
  }

  // eq. 2: exemplar pixel p is a candidate where |s_t - e_t(p)| < threshold
  bool allowed(const ExemplarLevel& E, int pixel, float transition, bool constrained) const {
    return !constrained || E.transition.empty() ||
           std::fabs(E.transition[std::size_t(pixel)] - transition) < threshold;
  }

  // Computes the texels of `need` at (l, k); their dependencies must be computed.
  void computeLayer(int l, int k, const SparseMask& need) {
    Layer& layer = layers[l][k];
    const int B = o.brick;
    std::vector<const std::pair<const BrickKey, std::vector<std::uint32_t>>*> todo;
    for (const auto& kv : need.bricks()) {
      todo.push_back(&kv);
      auto it = layer.bricks.find(kv.first);
      if (it == layer.bricks.end()) layer.bricks.emplace(kv.first, std::vector<State>(std::size_t(B) * B * B, State{}));
    }
    const double h = spacing(l);
    const bool constrained = !ex[0][l].transition.empty();
    parallelForDynamic(static_cast<std::int64_t>(todo.size()), 1, [&](std::int64_t bi) {
      const BrickKey key = todo[bi]->first;
      const std::vector<std::uint32_t>& rows = todo[bi]->second;
      std::vector<State>& out = layer.bricks.at(key);
      // the previous pass' states and colours in the brick's box dilated by r
      const int W = B + 2 * r;
      const Index3 base{key.x * B - r, key.y * B - r, key.z * B - r};
      std::vector<State> win;
      std::vector<float> col;
      if (k > 0) {  // copied brick by brick from the previous pass' bricks that overlap the box
        win.assign(std::size_t(W) * W * W, State{});
        const Layer& prev = layers[l][k - 1];
        for (int bz = floorDiv(base[2], B); bz <= floorDiv(base[2] + W - 1, B); ++bz)
          for (int by = floorDiv(base[1], B); by <= floorDiv(base[1] + W - 1, B); ++by)
            for (int bx = floorDiv(base[0], B); bx <= floorDiv(base[0] + W - 1, B); ++bx) {
              auto it = prev.bricks.find({bx, by, bz});
              if (it == prev.bricks.end()) continue;  // not needed by any texel of this brick
              const std::vector<State>& src = it->second;
              const int lo[3] = {std::max(base[0], bx * B), std::max(base[1], by * B), std::max(base[2], bz * B)};
              const int hi[3] = {std::min(base[0] + W, bx * B + B), std::min(base[1] + W, by * B + B),
                                 std::min(base[2] + W, bz * B + B)};
              for (int tz = lo[2]; tz < hi[2]; ++tz)
                for (int ty = lo[1]; ty < hi[1]; ++ty) {
                  const State* from = &src[(std::size_t(tz - bz * B) * B + (ty - by * B)) * B + (lo[0] - bx * B)];
                  State* to = &win[(std::size_t(tz - base[2]) * W + (ty - base[1])) * W + (lo[0] - base[0])];
                  std::copy(from, from + (hi[0] - lo[0]), to);
                }
            }
        // the window's colours, once (each texel is read by up to 3 N^2 taps)
        col.resize(win.size() * C);
        for (std::size_t w = 0; w < win.size(); ++w) colourInto(l, win[w], &col[w * C]);
      }
      std::vector<float> nb(std::size_t(N) * N * C);
      std::array<std::vector<float>, 3> projA;  // per plane: the triples read all three
      std::vector<int> cands;
      for (auto& pv : projA) pv.assign(std::size_t(o.pcaDims), 0.f);
      const bool triples = o.candidates3d > 0;
      std::pair<float, int> topA[3][kTopM];
      int topN[3] = {0, 0, 0};
      forEachBit(rows, B, [&](int x, int y, int z) {
        const Index3 t{key.x * B + x, key.y * B + y, key.z * B + z};
        State& s = out[(std::size_t(z) * B + y) * B + x];
        const Vec3 world(t[0] * h, t[1] * h, t[2] * h);
        const LazyGuidance::Sample gs = guidance.at(world);
        if (k == 0 && l == 0) {
          // With 3-D candidates, coherent patches (Lefebvre and Hoppe 2005's tiled start, in
          // 3-D): in blocks of kInitBlock^3 texels, plane a shows its exemplar shifted by a
          // random offset per block, the texel at its position projected on the plane's
          // axes; per-texel random pixels average to the exemplar's mean, whose nearest
          // matches are its flat patches (bench_lazy_cubes). Without them, random pixels
          // per texel: the coherent start took bark's fibres along the autochthon from 11.6
          // to 16.0 degrees off du (bench_lazy_fibres; docs/synthesis.md).
          if (!triples) {
            for (int a = 0; a < 3; ++a) {
              const ExemplarLevel& E = ex[of[a]][0];
              const int n = static_cast<int>(E.anchorPixel.size());
              int id = static_cast<int>(uniformInt(n, o.seed, kTagStart, a, t[0], t[1], t[2]));
              for (int tries = 0; tries < 64 && !allowed(E, E.anchorPixel[id], gs.transition, constrained); ++tries)
                id = static_cast<int>(uniformInt(n, o.seed, kTagStart, a, t[0], t[1], t[2], tries + 1));
              s.set(a, E.anchorX(id), E.anchorY(id));
            }
            s.setBest(1);
            return;
          }
          const Index3 blk{floorDiv(t[0], kInitBlock), floorDiv(t[1], kInitBlock), floorDiv(t[2], kInitBlock)};
          const Vec3 tv(t[0], t[1], t[2]);
          for (int a = 0; a < 3; ++a) {
            const ExemplarLevel& E = ex[of[a]][0];
            const int n = static_cast<int>(E.anchorPixel.size());
            const int wx = E.image.width - E.taps + 1, wy = E.image.height - E.taps + 1;
            const long long ox = static_cast<long long>(uniformInt(wx, o.seed, kTagStart, a, blk[0], blk[1], blk[2], 0));
            const long long oy = static_cast<long long>(uniformInt(wy, o.seed, kTagStart, a, blk[0], blk[1], blk[2], 1));
            const long long u = ox + std::llround(tv.dot(gs.axis[a][0])), v = oy + std::llround(tv.dot(gs.axis[a][1]));
            int id = E.anchorAt(E.half + static_cast<int>(((u % wx) + wx) % wx),
                                E.half + static_cast<int>(((v % wy) + wy) % wy));
            for (int tries = 0; tries < 64 && !allowed(E, E.anchorPixel[id], gs.transition, constrained); ++tries)
              id = static_cast<int>(uniformInt(n, o.seed, kTagStart, a, t[0], t[1], t[2], tries + 2));
            s.set(a, E.anchorX(id), E.anchorY(id));
          }
          s.setBest(1);
          return;
        }
        if (k == 0) {  // upsampling from the parent
          const Index3 P{floorDiv(t[0], 2), floorDiv(t[1], 2), floorDiv(t[2], 2)};
          const State& ps = state(l - 1, passCount[l - 1], P);
          const Vec3 d(t[0] - 2 * P[0], t[1] - 2 * P[1], t[2] - 2 * P[2]);
          for (int a = 0; a < 3; ++a) {
            const ExemplarLevel& E = ex[of[a]][l];
            const int ox = static_cast<int>(std::lround(d.dot(gs.axis[a][0])));
            const int oy = static_cast<int>(std::lround(d.dot(gs.axis[a][1])));
            auto [cx, cy] = clampAnchor(E, 2 * ps.x(a) + ox, 2 * ps.y(a) + oy);
            s.set(a, cx, cy);
          }
          s.setBest(ps.best());
          return;
        }
        // correction: per plane, the best candidate for the previous pass' neighbourhood
        float bestErr[3];
        for (int a = 0; a < 3; ++a) {
          const ExemplarLevel& E = ex[of[a]][l];
          std::vector<float>& proj = projA[a];
          const Vec3& e1 = gs.axis[a][0];
          const Vec3& e2 = gs.axis[a][1];
          int tapW[81];
          // the taps round(t + i e1 + j e2), in plain doubles (Eigen's temporaries here
          // stalled on store forwarding: a third of the pass)
          const double e1x = e1[0], e1y = e1[1], e1z = e1[2], e2x = e2[0], e2y = e2[1], e2z = e2[2];
          auto cell = [W](double v) { return std::clamp(static_cast<int>(std::floor(v)), 0, W - 1); };
          const float* mean = E.pca.mean.data();  // centred as gathered (no temporary below)
          for (int j = -half; j <= half; ++j) {
            const double rx = x + r + 0.5 + j * e2x, ry = y + r + 0.5 + j * e2y, rz = z + r + 0.5 + j * e2z;
            for (int i = -half; i <= half; ++i) {
              const int qx = cell(rx + i * e1x), qy = cell(ry + i * e1y), qz = cell(rz + i * e1z);
              const int w = (qz * W + qy) * W + qx;
              tapW[(j + half) * N + (i + half)] = w;
              const float* c = &col[std::size_t(w) * C];
              const std::size_t at = (std::size_t(j + half) * N + (i + half)) * C;
              for (int ch = 0; ch < C; ++ch) nb[at + ch] = c[ch] - mean[at + ch];
            }
          }
          const int D = E.pca.dims();
          {
            const Eigen::MatrixXf& BT = basisT[of[a]][l];
            Eigen::Map<const Eigen::VectorXf> xv(nb.data(), BT.cols());
            Eigen::Map<Eigen::VectorXf> yv(proj.data(), D);
            yv.noalias() = BT * xv;
          }
          cands.clear();
          for (int j = -1; j <= 1; ++j)
            for (int i = -1; i <= 1; ++i) {
              const State& q = win[std::size_t(tapW[(j + half) * N + (i + half)])];
              const int id = E.anchorAt(q.x(a) - i, q.y(a) - j);
              // coherent neighbours mostly propose the same pixel: each candidate once
              if (id < 0 || std::find(cands.begin(), cands.end(), id) != cands.end()) continue;
              cands.push_back(id);
              for (int c = 0; c < std::min(o.coherence, E.coherenceK); ++c) {
                const int p = E.coherence[std::size_t(id) * E.coherenceK + c];
                if (std::find(cands.begin(), cands.end(), p) == cands.end()) cands.push_back(p);
              }
            }
          // coherence along image x, two taps each way: along du in the planes that hold it
          // (planes 1 and 2 of Orient::Full and Du), the fibres' streamlines (Kabul et al.
          // section 5.3's ordering, as candidates: order-independent)
          for (int i : {-2, 2}) {
            if (i < -half || i > half) continue;
            const State& q = win[std::size_t(tapW[half * N + (i + half)])];
            const int id = E.anchorAt(q.x(a) - i, q.y(a));
            if (id >= 0 && std::find(cands.begin(), cands.end(), id) == cands.end()) cands.push_back(id);
          }
          cands.push_back(static_cast<int>(
              uniformInt(E.anchorPixel.size(), o.seed, kTagRandom, l, k, a, t[0], t[1], t[2])));
          if (triples) {  // the planes are chosen together below, from each plane's nearest
            auto& top = topA[a];
            int& m = topN[a];
            m = 0;
            for (int id : cands) {
              if (!allowed(E, E.anchorPixel[id], gs.transition, constrained)) continue;
              const std::pair<float, int> e(distance(E, proj.data(), D, id), id);
              if (m == kTopM && !(e < top[m - 1])) continue;
              int i = m < kTopM ? m++ : m - 1;  // insertion into the sorted few
              for (; i > 0 && e < top[i - 1]; --i) top[i] = top[i - 1];
              top[i] = e;
            }
            continue;
          }
          float best = std::numeric_limits<float>::infinity();
          int bestId = -1;
          for (int id : cands) {
            if (!allowed(E, E.anchorPixel[id], gs.transition, constrained)) continue;
            const float d2 = distance(E, proj.data(), D, id);
            if (d2 < best) {
              best = d2;
              bestId = id;
            }
          }
          if (bestId < 0) {  // eq. 2 forbids every candidate: keep the previous pixel
            const State& self = win[(std::size_t(z + r) * W + (y + r)) * W + (x + r)];
            s.set(a, self.x(a), self.y(a));
            bestErr[a] = std::numeric_limits<float>::max();
          } else {
            s.set(a, E.anchorX(bestId), E.anchorY(bestId));
            bestErr[a] = best;
          }
        }
        if (triples) {
          // Dong et al. 2008's 3-D candidates: every plane's candidate pixel with its K most
          // consistent triples, and the texel's own; the triple whose three neighbourhoods
          // are nearest in sum wins (on ties, the first)
          const State& self = win[(std::size_t(z + r) * W + (y + r)) * W + (x + r)];
          const ExemplarLevel* EL[3] = {&ex[of[0]][l], &ex[of[1]][l], &ex[of[2]][l]};
          int selfId[3];
          for (int a = 0; a < 3; ++a) selfId[a] = EL[a]->anchorAt(self.x(a), self.y(a));
          float best = std::numeric_limits<float>::infinity();
          int bestT[3] = {-1, -1, -1};
          float bestD[3] = {0, 0, 0};
          // (known: the plane whose distance the caller has, da; -1: none)
          auto consider = [&](int p0, int p1, int p2, int known = -1, float da = 0) {
            const int p[3] = {p0, p1, p2};
            float d[3], sum = 0;
            for (int a = 0; a < 3; ++a) {
              if (p[a] < 0 || !allowed(*EL[a], EL[a]->anchorPixel[p[a]], gs.transition, constrained)) return;
              d[a] = a == known ? da : distance(*EL[a], projA[a].data(), EL[a]->pca.dims(), p[a]);
              sum += d[a];
              if (sum >= best) return;
            }
            best = sum;
            for (int a = 0; a < 3; ++a) {
              bestT[a] = p[a];
              bestD[a] = d[a];
            }
          };
          consider(selfId[0], selfId[1], selfId[2]);
          const detail::Candidates3D& T = cand3[l];
          for (int a = 0; a < 3; ++a)
            for (int mi = 0; mi < topN[a]; ++mi)
              for (int kk = 0, id = topA[a][mi].second; kk < T.K; ++kk) {
                const int* o2 = T.triple(a, id, kk);
                const float da = topA[a][mi].first;  // computed above
                if (a == 0) consider(id, o2[0], o2[1], 0, da);
                else if (a == 1) consider(o2[0], id, o2[1], 1, da);
                else consider(o2[0], o2[1], id, 2, da);
              }
          if (bestT[0] < 0) {  // eq. 2 forbids every triple: keep the previous pixels
            s = self;
            return;
          }
          for (int a = 0; a < 3; ++a) s.set(a, EL[a]->anchorX(bestT[a]), EL[a]->anchorY(bestT[a]));
          s.setBest(static_cast<int>(std::min_element(bestD, bestD + 3) - bestD));
          return;
        }
        s.setBest(static_cast<int>(std::min_element(bestErr, bestErr + 3) - bestErr));
      });
    });
    layer.computed.unite(need);
    st.texels[l] += need.count();
    if (k > 0) st.corrections += need.count();
  }

  // Makes every texel of `want` at (l, k) computed, with its dependency cone.
  void ensure(int l, int k, const SparseMask& want, const Progress& progress) {
    const SparseMask need = want.minus(layers[l][k].computed);
    if (need.empty()) return;
    if (k > 0) ensure(l, k - 1, need.dilated(r), progress);
    else if (l > 0) ensure(l - 1, passCount[l - 1], need.halved(), progress);
    progress.update("lazy", (l + double(k) / (passCount[l] + 1)) / L);
    computeLayer(l, k, need);
  }

  // The request `want` (level l's final pass), in tiles of kTileBricks^3 bricks in key
  // order, within the cache budget (LazyOptions::cacheMb).
  void request(int l, const SparseMask& want, const Progress& progress) {
    const int k = passCount[l], B = o.brick;
    std::map<BrickKey, SparseMask> tiles;
    for (const auto& kv : want.bricks()) {
      const BrickKey& key = kv.first;  // (no structured binding: a lambda below captures it)
      const std::vector<std::uint32_t>& rows = kv.second;
      const BrickKey t{floorDiv(key.x, kTileBricks), floorDiv(key.y, kTileBricks), floorDiv(key.z, kTileBricks)};
      auto it = tiles.find(t);
      if (it == tiles.end()) it = tiles.emplace(t, SparseMask(B)).first;
      it->second.insertRows(key, rows);
    }
    const double budget = o.cacheMb * 1048576.0;
    for (const auto& [t, mask] : tiles) {
      ensure(l, k, mask, progress);
      std::size_t bytes = cacheBytes();
      st.peakCacheBytes = std::max(st.peakCacheBytes, bytes);
      if (bytes > budget) release(1);
    }
  }

  // Drops the intermediate passes of levels >= from (the coarsest level's cones are the
  // widest and shared by many tiles: a request keeps them); with finals, the final passes
  // of the levels above the coarsest too.
  void release(int from, bool finals = false) {
    for (int lv = from; lv < L; ++lv)
      for (int pk = 0; pk < passCount[lv] + (finals && lv > 0 ? 1 : 0); ++pk) layers[lv][pk] = Layer(o.brick);
    ++st.releases;
  }

  std::size_t cacheBytes() const {
    const std::size_t B3 = std::size_t(o.brick) * o.brick * o.brick;
    std::size_t bytes = 0;
    for (const auto& lv : layers)
      for (const Layer& la : lv)
        bytes += la.bricks.size() * (B3 * sizeof(State) + 64) + la.computed.brickCount() * (o.brick * o.brick * 4 + 64);
    return bytes;
  }

  void updateStats() {
    st.bricks = 0;
    for (const auto& lv : layers)
      for (const Layer& la : lv) st.bricks += la.bricks.size();
    st.cacheBytes = cacheBytes();
    st.peakCacheBytes = std::max(st.peakCacheBytes, st.cacheBytes);
  }

  void texelColour(int l, const State& s, float* rgb) const {
    float c[3] = {0, 0, 0};
    colourInto(l, s, c);
    for (int ch = 0; ch < 3; ++ch) rgb[ch] = C == 1 ? c[0] : c[ch];
  }
};

LazySynthesizer::LazySynthesizer(const CoordinateField& field, const Frames& frames, const Volume<float>* transition,
                                 const GuidedMaterial& material, const LazyOptions& options, const Progress& progress)
    : impl_(std::make_unique<Impl>(field, frames, transition, material, options, progress)) {}
LazySynthesizer::~LazySynthesizer() = default;

void LazySynthesizer::trim(bool keepTexels) { impl_->release(0, !keepTexels); }

void LazySynthesizer::forEachTexel(const std::function<void(const Index3&, const RGB8&)>& f) const {
  const Impl& m = *impl_;
  const int l = m.L - 1, k = m.passCount[l];
  m.layers[l][k].computed.forEach([&](const Index3& t) {
    float rgb[3];
    m.texelColour(l, m.state(l, k, t), rgb);
    f(t, {static_cast<std::uint8_t>(std::lround(std::clamp(rgb[0], 0.f, 255.f))),
          static_cast<std::uint8_t>(std::lround(std::clamp(rgb[1], 0.f, 255.f))),
          static_cast<std::uint8_t>(std::lround(std::clamp(rgb[2], 0.f, 255.f)))});
  });
}

const LazyOptions& LazySynthesizer::options() const { return impl_->o; }

LazyStats LazySynthesizer::stats() const {
  impl_->updateStats();
  return impl_->st;
}

int LazySynthesizer::levelFor(double footprintMm) const {
  const Impl& m = *impl_;
  if (!(footprintMm > m.o.pixelMm)) return m.L - 1;  // also NaN
  const int coarser = static_cast<int>(std::floor(std::log2(footprintMm / m.o.pixelMm) + 1e-9));
  return std::max(0, m.L - 1 - coarser);
}

std::vector<RGB8> LazySynthesizer::colours(const std::vector<Vec3>& points, const Progress& progress) {
  return colours(points, 0.0, progress);
}

std::vector<RGB8> LazySynthesizer::colours(const std::vector<Vec3>& points, double footprintMm,
                                           const Progress& progress) {
  Impl& m = *impl_;
  if (std::isnan(footprintMm) || footprintMm < 0)
    fail("lazy synthesis: the footprint of the requested points must be >= 0 mm (got {})", footprintMm);
  const int l = levelFor(footprintMm), k = m.passCount[l];
  const double h = m.spacing(l);
  SparseMask want(m.o.brick);
  for (const Vec3& p : points) {
    if (!p.allFinite()) fail("lazy synthesis: a requested point is not finite");
    const int x = static_cast<int>(std::floor(p[0] / h)), y = static_cast<int>(std::floor(p[1] / h)),
              z = static_cast<int>(std::floor(p[2] / h));
    for (int c = 0; c < 8; ++c) want.insert({x + (c & 1), y + ((c >> 1) & 1), z + ((c >> 2) & 1)});
  }
  m.request(l, want, progress);
  std::vector<RGB8> out(points.size());
  parallelFor(static_cast<std::int64_t>(points.size()), [&](std::int64_t i) {
    const Vec3 f = points[i] / h;
    const int x = static_cast<int>(std::floor(f[0])), y = static_cast<int>(std::floor(f[1])),
              z = static_cast<int>(std::floor(f[2]));
    const double fx = f[0] - x, fy = f[1] - y, fz = f[2] - z;
    double acc[3] = {0, 0, 0};
    for (int c = 0; c < 8; ++c) {
      const double w = ((c & 1) ? fx : 1 - fx) * (((c >> 1) & 1) ? fy : 1 - fy) * (((c >> 2) & 1) ? fz : 1 - fz);
      float rgb[3];
      m.texelColour(l, m.state(l, k, {x + (c & 1), y + ((c >> 1) & 1), z + ((c >> 2) & 1)}), rgb);
      for (int ch = 0; ch < 3; ++ch) acc[ch] += w * rgb[ch];
    }
    out[i] = {static_cast<std::uint8_t>(std::lround(std::clamp(acc[0], 0.0, 255.0))),
              static_cast<std::uint8_t>(std::lround(std::clamp(acc[1], 0.0, 255.0))),
              static_cast<std::uint8_t>(std::lround(std::clamp(acc[2], 0.0, 255.0)))};
  });
  m.st.requested += static_cast<std::int64_t>(points.size());
  return out;
}

}  // namespace anatex::synth
