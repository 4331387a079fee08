#include "anatex/synth/metrics.h"

#include <algorithm>
#include <cmath>
#include <map>

#include "anatex/core/error.h"
#include "anatex/core/parallel.h"
#include "anatex/core/random.h"

namespace anatex::synth {

SolidSamples toSamples(const Volume<std::uint8_t>& v) {
  SolidSamples s;
  s.size = v.grid.size;
  s.channels = 1;
  s.values.assign(v.data.begin(), v.data.end());
  return s;
}

SolidSamples toSamples(const Volume<RGB8>& v) {
  SolidSamples s;
  s.size = v.grid.size;
  s.channels = 3;
  s.values.resize(v.size() * 3);
  for (std::size_t n = 0; n < v.size(); ++n)
    for (int c = 0; c < 3; ++c) s.values[n * 3 + c] = v.data[n][c];
  return s;
}

void MetricsOptions::validate() const {
  if (taps < 2 || taps % 2) fail("--taps must be even and >= 2 (got {})", taps);
  if (spacings.empty()) fail("--spacings needs at least one tap spacing");
  for (int s : spacings)
    if (s < 1 || s > 16) fail("--spacings values must be in 1..16 (got {})", s);
  if (samplesPerOrientation < 16) fail("--samples must be at least 16 (got {})", samplesPerOrientation);
  if (exemplarSamples < 16) fail("--exemplar-samples must be at least 16 (got {})", exemplarSamples);
  if (exemplarSize != 0 && exemplarSize < taps) fail("--exemplar-size must be 0 or >= --taps (got {})", exemplarSize);
}

namespace {

struct Orientation {
  const char* name;
  double u[3], v[3];  // in-plane directions (columns, rows) in the local (or index) frame
  int exemplarAxis;
};

const Orientation kOrient[6] = {
    {"x", {0, 1, 0}, {0, 0, 1}, 0},
    {"y", {1, 0, 0}, {0, 0, 1}, 1},
    {"z", {1, 0, 0}, {0, 1, 0}, 2},
    {"oblique_xy", {M_SQRT1_2, -M_SQRT1_2, 0}, {0, 0, 1}, 0},
    {"oblique_xz", {M_SQRT1_2, 0, -M_SQRT1_2}, {0, 1, 0}, 2},
    {"oblique_yz", {0, M_SQRT1_2, -M_SQRT1_2}, {1, 0, 0}, 2},
};

struct Sampler {
  const SolidSamples& S;
  bool periodic;
  void at(const double p[3], float* out) const {
    sampleTrilinear(S.values.data(), S.size.data(), S.channels, periodic, p, out);
  }
};

double relFrob(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {
  double nb = b.norm();
  return nb > 0 ? (a - b).norm() / nb : 0.0;
}

Eigen::MatrixXd covariance(const std::vector<float>& rows, int D) {
  const std::size_t n = rows.size() / D;
  Eigen::Map<const Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>> M(rows.data(), n, D);
  Eigen::MatrixXd X = M.cast<double>();
  Eigen::RowVectorXd mean = X.colwise().mean();
  X.rowwise() -= mean;
  return (X.transpose() * X) / std::max<double>(1, double(n) - 1);
}

// Structure-tensor line strength of one gray image (Bigun & Granlund 1987; Jaehne,
// "Digital image processing", the coherence of the structure tensor): per pixel the
// gradient g (central differences of the neighbours, as `gray` handles borders), the
// tensor g g^T summed over the (4 sp + 1)^2 box around it (cut at the image border): the
// integration scale grows with sp, so that longer lines count at the larger sp. Its
// anisotropy a = lambda1 - lambda2 = sqrt((Jxx - Jyy)^2 + 4 Jxy^2) and trace
// t = lambda1 + lambda2. A gradient counts only where keep holds at the pixel and its four
// neighbours (keep is called with coordinates one outside the image, and must handle them
// as gray does), so that a mask's border is no line. Adds, over the pixels where
// keep(x, y), a to sums[0], t to sums[1], and a to sums[2] where the lines run within
// 11.25 degrees of an image axis: sums[0] / sums[1] is 1 for parallel lines and near 0
// for isotropic blobs or noise, weighted by contrast so that flat areas do not count;
// sums[2] / sums[0] is 0.25 for lines of uniformly distributed directions, more where
// bars follow the axes.
template <class Gray, class Keep>
void addLineSums(int W, int H, int sp, const Gray& gray, const Keep& keep, double sums[3]) {
  const std::size_t P = static_cast<std::size_t>(W) * H;
  std::vector<double> jxx(P), jxy(P), jyy(P);
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      const std::size_t i = static_cast<std::size_t>(y) * W + x;
      if (!keep(x, y) || !keep(x - 1, y) || !keep(x + 1, y) || !keep(x, y - 1) || !keep(x, y + 1)) {
        jxx[i] = jxy[i] = jyy[i] = 0;
        continue;
      }
      const double gx = gray(x + 1, y) - gray(x - 1, y), gy = gray(x, y + 1) - gray(x, y - 1);
      jxx[i] = gx * gx, jxy[i] = gx * gy, jyy[i] = gy * gy;
    }
  // Box sums: along x, then along y (separable).
  const int r = 2 * sp;
  auto box = [&](std::vector<double>& img) {
    std::vector<double> tmp(P);
    for (int y = 0; y < H; ++y)
      for (int x = 0; x < W; ++x) {
        double acc = 0;
        for (int dx = std::max(0, x - r); dx <= std::min(W - 1, x + r); ++dx) acc += img[static_cast<std::size_t>(y) * W + dx];
        tmp[static_cast<std::size_t>(y) * W + x] = acc;
      }
    for (int y = 0; y < H; ++y)
      for (int x = 0; x < W; ++x) {
        double acc = 0;
        for (int dy = std::max(0, y - r); dy <= std::min(H - 1, y + r); ++dy) acc += tmp[static_cast<std::size_t>(dy) * W + x];
        img[static_cast<std::size_t>(y) * W + x] = acc;
      }
  };
  box(jxx), box(jxy), box(jyy);
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      if (!keep(x, y)) continue;
      const std::size_t i = static_cast<std::size_t>(y) * W + x;
      const double an = std::sqrt((jxx[i] - jyy[i]) * (jxx[i] - jyy[i]) + 4 * jxy[i] * jxy[i]);
      sums[0] += an;
      sums[1] += jxx[i] + jyy[i];
      // The gradient's dominant direction, 0.5 atan2(2 Jxy, Jxx - Jyy), in [0, 90) degrees
      // off the x axis after folding; the lines run across it, so the same test holds.
      const double t = std::fmod(std::abs(0.5 * std::atan2(2 * jxy[i], jxx[i] - jyy[i])) * 180.0 / M_PI, 90.0);
      if (an > 0 && std::min(t, 90.0 - t) <= 11.25) sums[2] += an;
    }
}

}  // namespace

nlohmann::json computeMetrics(const SolidSamples& solid, const std::array<const Image2D*, 3>& exemplars,
                              const MetricsOptions& o, const Volume<std::uint8_t>* mask, const Volume<Mat3f>* frames,
                              const Progress& progress) {
  o.validate();
  const int C = solid.channels;
  if (!exemplars[0] && !exemplars[1] && !exemplars[2]) fail("metrics need an exemplar (--exemplar)");
  for (int a = 0; a < 3; ++a) {
    if (!exemplars[a]) continue;  // a free slice orientation: not judged
    int ec = exemplars[a]->channels >= 3 ? 3 : 1;
    if (ec != C) fail("the volume has {} channel(s) but the exemplar has {} (--exemplar / --volume)", C, ec);
  }
  if (mask && mask->grid.size != solid.size) fail("the mask's size differs from the volume's (--mask)");
  if (frames && frames->grid.size != solid.size) fail("the frames' size differs from the volume's (--frame)");
  const std::size_t V = static_cast<std::size_t>(solid.size[0]) * solid.size[1] * solid.size[2];
  nlohmann::json j;

  // Prepared exemplars, distinct.
  std::map<const Image2D*, int> ids;
  std::vector<FloatImage> prepared;
  std::array<int, 3> exOf{-1, -1, -1};  // -1: a free orientation
  for (int a = 0; a < 3; ++a) {
    if (!exemplars[a]) continue;
    auto it = ids.find(exemplars[a]);
    if (it == ids.end()) {
      it = ids.emplace(exemplars[a], static_cast<int>(prepared.size())).first;
      prepared.push_back(downsampleToMaxSide(toFloat(*exemplars[a]), o.exemplarSize));
    }
    exOf[a] = it->second;
  }

  // ---------------------------------------------------------------- histogram
  {
    const int B = 32;
    std::vector<double> sum(C, 0), sum2(C, 0), esum(C, 0), esum2(C, 0);
    std::vector<std::vector<double>> hs(C, std::vector<double>(B, 0)), he = hs;
    std::size_t count = 0, ecount = 0;
    for (std::size_t v = 0; v < V; ++v) {
      if (mask && !mask->data[v]) continue;
      for (int c = 0; c < C; ++c) {
        double x = solid.values[v * C + c];
        sum[c] += x;
        sum2[c] += x * x;
        hs[c][std::clamp(static_cast<int>(x * B / 256), 0, B - 1)] += 1;
      }
      ++count;
    }
    for (const FloatImage& E : prepared)
      for (std::size_t px = 0; px < E.v.size() / E.channels; ++px) {
        for (int c = 0; c < C; ++c) {
          double x = E.v[px * E.channels + c];
          esum[c] += x;
          esum2[c] += x * x;
          he[c][std::clamp(static_cast<int>(x * B / 256), 0, B - 1)] += 1;
        }
        ++ecount;
      }
    nlohmann::json h;
    for (int c = 0; c < C; ++c) {
      double m = count ? sum[c] / count : 0, sd = count ? std::sqrt(std::max(0.0, sum2[c] / count - m * m)) : 0;
      double em = esum[c] / ecount, esd = std::sqrt(std::max(0.0, esum2[c] / ecount - em * em));
      double l1 = 0;
      for (int b = 0; b < B; ++b) l1 += std::abs(hs[c][b] / std::max<std::size_t>(1, count) - he[c][b] / ecount);
      h["solid_mean"].push_back(m);
      h["solid_std"].push_back(sd);
      h["exemplar_mean"].push_back(em);
      h["exemplar_std"].push_back(esd);
      h["mean_deviation_pct"].push_back(em > 0 ? 100.0 * (m - em) / em : 0.0);
      h["std_deviation_pct"].push_back(esd > 0 ? 100.0 * (sd - esd) / esd : 0.0);
      h["l1"].push_back(l1);
    }
    h["voxels"] = count;
    j["histogram"] = h;
  }

  // ---------------------------------------------------------------- gradients and seams
  // Mean absolute forward difference along each axis, split by the parity of the lower
  // voxel's coordinate (edges i -> i + 1 with i even / odd), over voxel pairs inside the
  // mask (wrapping only when periodic). The synthesis centres sit on a lattice of even
  // coordinates, so its window borders fall on one parity: a solid assembled from
  // axis-aligned blocks has a parity ratio (odd / even) away from 1, and slices 2k and
  // 2k + 1 that copy each other give an even-edge difference near 0 along that axis.
  {
    const Index3 n = solid.size;
    nlohmann::json g;
    for (int d = 0; d < 3; ++d) {
      double sum[2] = {0, 0};
      std::size_t cnt[2] = {0, 0}, equal = 0;
      for (int z = 0; z < n[2]; ++z)
        for (int y = 0; y < n[1]; ++y)
          for (int x = 0; x < n[0]; ++x) {
            Index3 a{x, y, z}, b = a;
            b[d] += 1;
            if (b[d] >= n[d]) {
              if (!o.periodic) continue;
              b[d] = 0;
            }
            const std::size_t la = (static_cast<std::size_t>(a[2]) * n[1] + a[1]) * n[0] + a[0];
            const std::size_t lb = (static_cast<std::size_t>(b[2]) * n[1] + b[1]) * n[0] + b[0];
            if (mask && (!mask->data[la] || !mask->data[lb])) continue;
            double acc = 0;
            for (int c = 0; c < C; ++c) acc += std::abs(solid.values[la * C + c] - solid.values[lb * C + c]);
            equal += acc == 0;
            sum[a[d] & 1] += acc / C;
            ++cnt[a[d] & 1];
          }
      const double even = cnt[0] ? sum[0] / cnt[0] : 0, odd = cnt[1] ? sum[1] / cnt[1] : 0;
      const double all = cnt[0] + cnt[1] ? (sum[0] + sum[1]) / (cnt[0] + cnt[1]) : 0;
      const std::string ax(1, "xyz"[d]);
      g[ax] = {{"mean", all},
               {"even_edges", even},
               {"odd_edges", odd},
               {"parity_ratio", even > 0 ? odd / even : 0.0},
               {"equal_fraction", cnt[0] + cnt[1] ? double(equal) / (cnt[0] + cnt[1]) : 0.0}};
    }
    // The exemplars' own mean absolute difference along columns and rows (pooled, and per
    // prepared exemplar for the sharpness below).
    double ec = 0, er = 0;
    std::size_t nc = 0, nr = 0, eqPairs = 0;
    std::vector<double> colMean(prepared.size(), 0.0), rowMean(prepared.size(), 0.0);
    for (std::size_t e = 0; e < prepared.size(); ++e) {
      const FloatImage& E = prepared[e];
      // The exemplar as the solid's voxels hold it: rounded to 8 bits.
      auto q = [&](int x, int y, int c) { return std::round(E.at(x, y, c)); };
      double ce = 0, re = 0;
      for (int y = 0; y < E.height; ++y)
        for (int x = 0; x < E.width; ++x) {
          double dc = 0, dr = 0;
          for (int c = 0; c < C; ++c) {
            if (x + 1 < E.width) dc += std::abs(q(x + 1, y, c) - q(x, y, c));
            if (y + 1 < E.height) dr += std::abs(q(x, y + 1, c) - q(x, y, c));
          }
          ce += dc / C;
          re += dr / C;
          if (x + 1 < E.width) eqPairs += dc == 0;
          if (y + 1 < E.height) eqPairs += dr == 0;
        }
      const std::size_t ncE = static_cast<std::size_t>(E.width - 1) * E.height, nrE = static_cast<std::size_t>(E.width) * (E.height - 1);
      colMean[e] = ncE ? ce / ncE : 0.0;
      rowMean[e] = nrE ? re / nrE : 0.0;
      ec += ce;
      er += re;
      nc += ncE;
      nr += nrE;
    }
    // sharpness: each axis' mean difference over what the slice orientations that contain
    // the axis imply (slice x: columns -> y, rows -> z; slice y: columns -> x, rows -> z;
    // slice z: columns -> x, rows -> y). Below 1: blur; above 1: noise or seams.
    {
      // Each axis' two (slice orientation, exemplar direction) pairs (kAxisSeenBy); a free orientation
      // implies nothing, and an axis that lies only in free orientations gets no figure.
      double sumSharp = 0;
      int nSharp = 0;
      for (int d = 0; d < 3; ++d) {
        double expect = 0;
        int n = 0;
        for (const auto& pr : kAxisSeenBy[d])  // {slice, 0 col / 1 row}
          if (exOf[pr[0]] >= 0) expect += pr[1] ? rowMean[exOf[pr[0]]] : colMean[exOf[pr[0]]], ++n;
        if (n == 0) continue;
        expect /= n;
        const std::string ax(1, "xyz"[d]);
        const double sh = expect > 0 ? g[ax]["mean"].get<double>() / expect : 0.0;
        g[ax]["sharpness"] = sh;
        sumSharp += sh;
        ++nSharp;
      }
      g["sharpness_mean"] = nSharp ? sumSharp / nSharp : 0.0;
    }
    g["exemplar_columns"] = nc ? ec / nc : 0.0;
    g["exemplar_rows"] = nr ? er / nr : 0.0;
    g["exemplar_equal_fraction"] = nc + nr ? double(eqPairs) / (nc + nr) : 0.0;
    // Parity figure: the largest |log(odd / even)| over the axes, as a ratio (1 = no
    // lattice-aligned structure).
    double worst = 1;
    for (int d = 0; d < 3; ++d) {
      double r = g[std::string(1, "xyz"[d])]["parity_ratio"].get<double>();
      if (r > 0) worst = std::max(worst, std::max(r, 1 / r));
    }
    g["parity_worst"] = worst;
    j["gradient"] = g;
  }

  // ---------------------------------------------------------------- edge orientation
  // Blocky seams are axis-aligned edges. Sobel gradients of the channel mean on every
  // axis slice of the solid (inside the mask; border taps clamped, or wrapped when
  // periodic) and on the exemplars; among the strong edges (magnitude at least the
  // exemplars' 80th percentile), the fraction whose direction lies within 11.25 degrees of
  // a slice axis (0.25 for uniformly distributed directions). At each tap spacing s (the
  // Sobel taps s apart), so that the borders of large blocks count at s = 2, 4.
  // The channel mean of an exemplar pixel (clamped at its border) and of a solid voxel
  // (wrapped when periodic, else clamped), for the edge and line figures.
  auto exemplarLum = [C](const FloatImage& E, int x, int y) {
    x = std::clamp(x, 0, E.width - 1);
    y = std::clamp(y, 0, E.height - 1);
    double v = 0;
    for (int c = 0; c < C; ++c) v += E.at(x, y, c);
    return v / C;
  };
  const Index3 n = solid.size;
  auto voxelIndex = [&](Index3 c) {
    for (int d = 0; d < 3; ++d) c[d] = wrapOrClampIndex(c[d], n[d], o.periodic);
    return (static_cast<std::size_t>(c[2]) * n[1] + c[1]) * n[0] + c[0];
  };
  auto voxelLum = [&](const Index3& c) {
    const std::size_t l = voxelIndex(c);
    double v = 0;
    for (int ch = 0; ch < C; ++ch) v += solid.values[l * C + ch];
    return v / C;
  };
  nlohmann::json edgesAll;
  for (int sp : o.spacings) {
    auto aligned = [](double gx, double gy) {
      double t = std::fmod(std::atan2(std::abs(gy), std::abs(gx)) * 180.0 / M_PI, 90.0);
      return std::min(t, 90.0 - t) <= 11.25;
    };
    std::vector<double> emag;
    std::vector<std::pair<double, bool>> eedges;
    for (const FloatImage& E : prepared) {
      auto gray = [&](int x, int y) { return exemplarLum(E, x, y); };
      for (int y = 0; y < E.height; ++y)
        for (int x = 0; x < E.width; ++x) {
          double gx = (gray(x + sp, y - sp) + 2 * gray(x + sp, y) + gray(x + sp, y + sp)) -
                      (gray(x - sp, y - sp) + 2 * gray(x - sp, y) + gray(x - sp, y + sp));
          double gy = (gray(x - sp, y + sp) + 2 * gray(x, y + sp) + gray(x + sp, y + sp)) -
                      (gray(x - sp, y - sp) + 2 * gray(x, y - sp) + gray(x + sp, y - sp));
          double m = std::hypot(gx, gy);
          emag.push_back(m);
          eedges.push_back({m, aligned(gx, gy)});
        }
    }
    std::vector<double> sorted = emag;
    std::sort(sorted.begin(), sorted.end());
    const double thr = sorted.empty() ? 0 : sorted[std::min(sorted.size() - 1, sorted.size() * 8 / 10)];
    std::size_t eStrong = 0, eAligned = 0;
    for (auto& [m, al] : eedges)
      if (m >= thr && m > 0) ++eStrong, eAligned += al;
    nlohmann::json ej;
    std::size_t allStrong = 0, allAligned = 0;
    for (int a = 0; a < 3; ++a) {
      if (exOf[a] < 0) continue;  // a free orientation
      const int p = kSlicePlane[a][0], q = kSlicePlane[a][1];
      std::vector<std::size_t> strong(n[2], 0), al(n[2], 0);
      parallelFor(n[2], [&](std::int64_t z) {
        for (int y = 0; y < n[1]; ++y)
          for (int x = 0; x < n[0]; ++x) {
            const Index3 c{x, y, static_cast<int>(z)};
            if (mask && !mask->data[(static_cast<std::size_t>(z) * n[1] + y) * n[0] + x]) continue;
            auto g = [&](int dp, int dq) {
              Index3 u = c;
              u[p] += dp * sp;
              u[q] += dq * sp;
              return voxelLum(u);
            };
            double gp = (g(1, -1) + 2 * g(1, 0) + g(1, 1)) - (g(-1, -1) + 2 * g(-1, 0) + g(-1, 1));
            double gq = (g(-1, 1) + 2 * g(0, 1) + g(1, 1)) - (g(-1, -1) + 2 * g(0, -1) + g(1, -1));
            double m = std::hypot(gp, gq);
            if (m >= thr && m > 0) {
              ++strong[z];
              al[z] += aligned(gp, gq);
            }
          }
      });
      std::size_t st = 0, sa = 0;
      for (int z = 0; z < n[2]; ++z) st += strong[z], sa += al[z];
      allStrong += st;
      allAligned += sa;
      ej[std::string(1, "xyz"[a])] = st ? double(sa) / st : 0.0;
    }
    ej["solid"] = allStrong ? double(allAligned) / allStrong : 0.0;
    ej["exemplar"] = eStrong ? double(eAligned) / eStrong : 0.0;
    ej["ratio"] = eStrong && eAligned && allStrong ? ej["solid"].get<double>() / ej["exemplar"].get<double>() : 0.0;
    ej["strong_edge_threshold"] = thr;
    edgesAll[std::to_string(sp)] = ej;
  }
  j["axis_aligned_edges"] = edgesAll;

  // ---------------------------------------------------------------- lines
  // Oriented structure (blades, fibres): the structure-tensor line strength (addLineSums)
  // of every slice of each judged orientation, against its exemplar's; per tap spacing
  // (the tensor's integration box, (4 s + 1)^2).
  // Below 1: the slices' lines are shorter or broken up (specks); above 1: streaks.
  nlohmann::json linesAll;
  for (int sp : o.spacings) {
    nlohmann::json lj;
    double sumRatio = 0;
    int nRatio = 0;
    for (int a = 0; a < 3; ++a) {
      if (exOf[a] < 0) continue;  // a free orientation
      const FloatImage& E = prepared[exOf[a]];
      double es[3] = {0, 0, 0};
      addLineSums(
          E.width, E.height, sp, [&](int x, int y) { return exemplarLum(E, x, y); }, [](int, int) { return true; }, es);
      const int p = kSlicePlane[a][0], q = kSlicePlane[a][1];
      std::vector<std::array<double, 3>> perSlice(n[a], {0.0, 0.0, 0.0});
      parallelFor(n[a], [&](std::int64_t k) {
        auto voxel = [&](int x, int y) {
          Index3 c{};
          c[a] = static_cast<int>(k), c[p] = x, c[q] = y;
          return c;
        };
        double ss[3] = {0, 0, 0};
        addLineSums(
            n[p], n[q], sp, [&](int x, int y) { return voxelLum(voxel(x, y)); },
            [&](int x, int y) { return !mask || mask->data[voxelIndex(voxel(x, y))] != 0; },
            ss);
        perSlice[k] = {ss[0], ss[1], ss[2]};
      });
      double ss[3] = {0, 0, 0};
      for (const auto& t : perSlice)  // in slice order
        for (int i = 0; i < 3; ++i) ss[i] += t[i];
      const double sf = ss[1] > 0 ? ss[0] / ss[1] : 0.0, ef = es[1] > 0 ? es[0] / es[1] : 0.0;
      const double ratio = ef > 0 ? sf / ef : 0.0;
      lj[std::string(1, "xyz"[a])] = {{"solid", sf},
                                      {"exemplar", ef},
                                      {"ratio", ratio},
                                      {"solid_axis_aligned", ss[0] > 0 ? ss[2] / ss[0] : 0.0},
                                      {"exemplar_axis_aligned", es[0] > 0 ? es[2] / es[0] : 0.0}};
      sumRatio += ratio;
      ++nRatio;
    }
    lj["ratio_mean"] = nRatio ? sumRatio / nRatio : 0.0;
    linesAll[std::to_string(sp)] = lj;
  }
  j["lines"] = linesAll;

  // Candidate centres: inside the mask when given.
  std::vector<std::size_t> inside;
  if (mask)
    for (std::size_t v = 0; v < V; ++v)
      if (mask->data[v]) inside.push_back(v);
  if (mask && inside.empty()) fail("the mask is empty (--mask)");

  Sampler sampler{solid, o.periodic};
  const int N = o.taps, h = N / 2, D = N * N * C;
  nlohmann::json energy, completeness, spectrum, coverage;
  int step = 0;
  const int steps = static_cast<int>(o.spacings.size());
  for (int s : o.spacings) {
    const std::string key = std::to_string(s);
    // Exemplar levels at this spacing (full neighbourhoods, PCA, ANN; no k-coherence).
    std::vector<ExemplarLevel> ex;
    bool ok = true;
    for (const FloatImage& img : prepared) {
      ExemplarLevelOptions lo;
      lo.taps = N;
      lo.spacing = s;
      lo.coherenceK = 0;
      lo.pcaVariance = o.pcaVariance;
      lo.pcaMaxDims = o.pcaMaxDims;
      lo.annEps = o.annEps;
      if ((N - 1) * s >= std::min(img.width, img.height)) {
        ok = false;
        break;
      }
      ex.push_back(buildExemplarLevel(img, lo));
    }
    if (!ok) {
      energy[key] = nullptr;
      continue;
    }
    std::array<std::vector<float>, 6> nbs;     // sampled slice neighbourhoods per orientation
    std::array<std::vector<int>, 6> matches;   // their nearest exemplar anchors
    nlohmann::json e;
    double axisSum = 0, obliqueSum = 0;
    int axisCount = 0, obliqueCount = 0;
    for (int oi = 0; oi < 6; ++oi) {
      const Orientation& O = kOrient[oi];
      if (exOf[O.exemplarAxis] < 0) continue;  // judged by a free orientation's exemplar: skipped
      const ExemplarLevel& E = ex[exOf[O.exemplarAxis]];
      const int M = o.samplesPerOrientation;
      nbs[oi].assign(static_cast<std::size_t>(M) * D, 0.f);
      matches[oi].assign(M, -1);
      std::vector<double> dist(M, 0), kopf(M, 0);
      parallelForDynamic(M, 32, [&](std::int64_t m) {
        std::size_t v;
        const std::uint64_t k = hashKeys(o.seed, 0x3e7ULL, s, oi, m);
        if (mask) v = inside[uniformInt(inside.size(), k)];
        else v = uniformInt(V, k);
        const int cx = static_cast<int>(v % solid.size[0]), cy = static_cast<int>((v / solid.size[0]) % solid.size[1]),
                  cz = static_cast<int>(v / (static_cast<std::size_t>(solid.size[0]) * solid.size[1]));
        double u[3], w[3];
        if (frames) {
          const float* R = frames->data[v].data();
          for (int d = 0; d < 3; ++d) {
            u[d] = R[0 * 3 + d] * O.u[0] + R[1 * 3 + d] * O.u[1] + R[2 * 3 + d] * O.u[2];
            w[d] = R[0 * 3 + d] * O.v[0] + R[1 * 3 + d] * O.v[1] + R[2 * 3 + d] * O.v[2];
          }
        } else {
          for (int d = 0; d < 3; ++d) {
            u[d] = O.u[d];
            w[d] = O.v[d];
          }
        }
        float* q = &nbs[oi][static_cast<std::size_t>(m) * D];
        for (int b = 0; b < N; ++b)
          for (int t = 0; t < N; ++t) {
            double p[3];
            for (int d = 0; d < 3; ++d) p[d] = (d == 0 ? cx : d == 1 ? cy : cz) + s * ((t - h) * u[d] + (b - h) * w[d]);
            sampler.at(p, q + (b * N + t) * C);
          }
        std::vector<float> y(E.pca.dims()), full(D);
        E.pca.project(q, y.data());
        int idx;
        float d2;
        E.ann.knn(y.data(), 1, o.annEps, &idx, &d2);
        E.neighbourhood(idx, full.data());
        double acc = 0;
        for (int t = 0; t < D; ++t) acc += double(q[t] - full[t]) * (q[t] - full[t]);
        matches[oi][m] = idx;
        dist[m] = std::sqrt(acc / D);
        kopf[m] = std::pow(acc, o.r / 2);
      });
      double sum = 0, ksum = 0;
      for (int m = 0; m < M; ++m) {
        sum += dist[m];
        ksum += kopf[m];
      }
      e[O.name] = sum / M;
      e[std::string(O.name) + "_kopf"] = ksum / M;
      (oi < 3 ? axisSum : obliqueSum) += sum / M;
      ++(oi < 3 ? axisCount : obliqueCount);
    }
    e["axes_mean"] = axisSum / axisCount;  // at least one axis is judged
    e["oblique_mean"] = obliqueCount ? nlohmann::json(obliqueSum / obliqueCount) : nlohmann::json(nullptr);
    energy[key] = e;

    // Completeness: exemplar -> nearest slice neighbourhood (all orientations pooled),
    // compared in the PCA space of the first exemplar, full distance on the winner.
    {
      const ExemplarLevel& E0 = ex[0];
      const int dd = E0.pca.dims();
      std::vector<float> all;
      for (int oi = 0; oi < 6; ++oi) all.insert(all.end(), nbs[oi].begin(), nbs[oi].end());
      const int total = static_cast<int>(all.size() / D);
      Eigen::Map<Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>> A(all.data(), total, D);
      Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> P =
          (A.rowwise() - E0.pca.mean.transpose()) * E0.pca.basis;
      AnnIndex db;
      db.build(P.data(), total, dd);
      const int Q = std::min<int>(o.exemplarSamples, static_cast<int>(E0.anchorPixel.size()));
      std::vector<double> toSolid(Q), own(Q);
      const int sep = N * s;
      parallelForDynamic(Q, 16, [&](std::int64_t qi) {
        const int id = static_cast<int>(uniformInt(E0.anchorPixel.size(), o.seed, 0xc0ULL, s, qi));
        std::vector<float> x(D), other(D);
        E0.neighbourhood(id, x.data());
        const float* y = E0.projected.row(id).data();
        int nn;
        float d2;
        db.knn(y, 1, o.annEps, &nn, &d2);
        double acc = 0;
        for (int t = 0; t < D; ++t) acc += double(x[t] - all[static_cast<std::size_t>(nn) * D + t]) * (x[t] - all[static_cast<std::size_t>(nn) * D + t]);
        toSolid[qi] = std::sqrt(acc / D);
        // Own figure: the exact nearest non-overlapping exemplar neighbourhood (in PCA
        // space, as the synthesis' LevelRecord::exemplarOwn).
        const int ax = E0.anchorX(id), ay = E0.anchorY(id);
        const int best = E0.ann.nearestWhere(
            y, [&](int t) { return std::max(std::abs(E0.anchorX(t) - ax), std::abs(E0.anchorY(t) - ay)) >= sep; },
            nullptr);
        if (best < 0) {
          own[qi] = 0;
          return;
        }
        E0.neighbourhood(best, other.data());
        acc = 0;
        for (int t = 0; t < D; ++t) acc += double(x[t] - other[t]) * (x[t] - other[t]);
        own[qi] = std::sqrt(acc / D);
      });
      double a = 0, b = 0;
      for (int qi = 0; qi < Q; ++qi) {
        a += toSolid[qi];
        b += own[qi];
      }
      a /= Q;
      b /= Q;
      completeness[key] = {{"solid_to_exemplar", a}, {"exemplar_own", b}, {"ratio", b > 0 ? a / b : 0.0}};
    }

    // Spectrum: patch covariance of axis and oblique samples vs the exemplar(s).
    {
      std::vector<float> erows;
      for (const ExemplarLevel& E : ex)
        for (int id = 0; id < static_cast<int>(E.anchorPixel.size()); ++id) {
          std::vector<float> x(D);
          E.neighbourhood(id, x.data());
          erows.insert(erows.end(), x.begin(), x.end());
        }
      Eigen::MatrixXd Ce = covariance(erows, D);
      std::vector<float> axisRows, oblRows;
      for (int oi = 0; oi < 6; ++oi) (oi < 3 ? axisRows : oblRows).insert((oi < 3 ? axisRows : oblRows).end(), nbs[oi].begin(), nbs[oi].end());
      spectrum[key] = {{"axes", relFrob(covariance(axisRows, D), Ce)},
                       {"oblique", oblRows.empty() ? nlohmann::json(nullptr) : nlohmann::json(relFrob(covariance(oblRows, D), Ce))}};
    }

    // Coverage: exemplar pixels covered by the matched neighbourhoods of axis samples.
    {
      nlohmann::json cj;
      for (std::size_t e = 0; e < ex.size(); ++e) {
        const ExemplarLevel& E = ex[e];
        std::vector<double> use(static_cast<std::size_t>(E.image.width) * E.image.height, 0);
        double total = 0;
        for (int oi = 0; oi < 3; ++oi) {
          if (exOf[kOrient[oi].exemplarAxis] != static_cast<int>(e)) continue;
          for (int m : matches[oi]) {
            for (int b = 0; b < N; ++b)
              for (int t = 0; t < N; ++t)
                use[static_cast<std::size_t>(E.anchorY(m) + s * (b - h)) * E.image.width + E.anchorX(m) + s * (t - h)] += 1;
            total += N * N;
          }
        }
        // Only pixels that some anchor's taps can reach count.
        std::vector<char> reach(use.size(), 0);
        for (int id = 0; id < static_cast<int>(E.anchorPixel.size()); ++id)
          for (int b = 0; b < N; ++b)
            for (int t = 0; t < N; ++t)
              reach[static_cast<std::size_t>(E.anchorY(id) + s * (b - h)) * E.image.width + E.anchorX(id) + s * (t - h)] = 1;
        std::size_t used = 0, reachable = 0;
        double mx = 0;
        for (std::size_t p = 0; p < use.size(); ++p) {
          if (!reach[p]) continue;
          ++reachable;
          used += use[p] > 0;
          mx = std::max(mx, use[p]);
        }
        double meanUse = total / std::max<std::size_t>(1, reachable);
        cj.push_back({{"fraction_used", double(used) / std::max<std::size_t>(1, reachable)},
                      {"max_use_vs_uniform", meanUse > 0 ? mx / meanUse : 0.0}});
      }
      coverage[key] = cj.size() == 1 ? cj[0] : cj;
    }
    progress.update("metrics", double(++step) / steps);
  }
  j["energy"] = energy;
  j["completeness"] = completeness;
  j["spectrum"] = spectrum;
  j["coverage"] = coverage;
  j["taps"] = N;
  j["samples_per_orientation"] = o.samplesPerOrientation;
  return j;
}

}  // namespace anatex::synth
