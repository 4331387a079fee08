#include "anatex/synth/engine/exemplar_set.h"

#include <algorithm>
#include <cmath>
#include <map>

#include "anatex/core/error.h"
#include "anatex/core/parallel.h"

namespace anatex::synth::engine {

namespace {

double ownFigure(const ExemplarLevel& E, int taps) {
  const int nA = static_cast<int>(E.anchorPixel.size()), Q = std::min(nA, 1024), D = E.dimension();
  const int sep = taps;
  std::vector<double> own(Q, -1.0);
  parallelForDynamic(Q, 8, [&](std::int64_t qi) {
    const int id = static_cast<int>((static_cast<std::int64_t>(qi) * nA) / Q);
    const int x = E.anchorX(id), y = E.anchorY(id);
    // The exact nearest in PCA space among the anchors that do not overlap this one.
    const int best = E.ann.nearestWhere(
        E.projected.row(id).data(),
        [&](int t) { return std::max(std::abs(E.anchorX(t) - x), std::abs(E.anchorY(t) - y)) >= sep; }, nullptr);
    if (best < 0) return;
    std::vector<float> a(D), b(D);
    E.neighbourhood(id, a.data());
    E.neighbourhood(best, b.data());
    double acc = 0;
    for (int t = 0; t < D; ++t) acc += double(a[t] - b[t]) * (a[t] - b[t]);
    own[qi] = std::sqrt(acc / D);
  });
  double sum = 0;
  int cnt = 0;
  for (double v : own)
    if (v >= 0) sum += v, ++cnt;
  return cnt ? sum / cnt : 0.0;
}

// Every pixel of an image of 3 or more channels has R = G = B.
bool grayAsRgb(const Image2D& im) {
  if (im.channels < 3) return false;
  const std::size_t P = static_cast<std::size_t>(im.width) * im.height;
  for (std::size_t p = 0; p < P; ++p) {
    const std::uint8_t* px = &im.pixels[p * im.channels];
    if (px[0] != px[1] || px[0] != px[2]) return false;
  }
  return true;
}

// The first channel of an image, as a gray image.
Image2D firstChannel(const Image2D& im) {
  Image2D g(im.width, im.height, 1);
  const std::size_t P = static_cast<std::size_t>(im.width) * im.height;
  for (std::size_t p = 0; p < P; ++p) g.pixels[p] = im.pixels[p * im.channels];
  return g;
}

}  // namespace

ExemplarSet::ExemplarSet(const std::array<const Exemplar*, 3>& ex, const SynthOptions& o, const Progress& progress) {
  std::map<const Exemplar*, int> ids;
  for (int a = 0; a < 3; ++a) {
    if (!o.axes[a]) continue;
    if (!ex[a]) fail("no exemplar for the slices orthogonal to {} (--exemplar-{})", "xyz"[a], "xyz"[a]);
    auto it = ids.find(ex[a]);
    if (it == ids.end()) it = ids.emplace(ex[a], static_cast<int>(ids.size())).first;
    of_[a] = it->second;
  }
  std::vector<const Exemplar*> list(ids.size());
  for (auto& [p, id] : ids) list[id] = p;
  bool feature = false;
  for (std::size_t e = 0; e < list.size(); ++e) {
    const Exemplar& E = *list[e];
    if (E.image.width <= 0 || E.image.height <= 0) fail("exemplar {} is empty (--exemplar)", e);
    int c = E.image.channels >= 3 ? 3 : 1;
    if (colourC_ == 0) colourC_ = c;
    if (c != colourC_) fail("the exemplars mix gray and colour images (--exemplar-x/-y/-z must all be gray or all RGB)");
    const bool hasF = E.feature.has_value();
    if (e == 0) feature = hasF;
    else if (hasF != feature) fail("either every exemplar has a feature mask or none (--feature)");
  }
  outputC_ = colourC_;
  bool gray = colourC_ == 3;
  for (const Exemplar* E : list) gray = gray && grayAsRgb(E->image);
  if (gray) colourC_ = 1;  // synthesised as one channel, written as RGB
  C_ = colourC_ + (feature ? 1 : 0);
  levels_.resize(list.size());
  hasTransition_.assign(list.size(), false);
  const int L = o.levels;
  for (std::size_t e = 0; e < list.size(); ++e) {
    const Exemplar& E = *list[e];
    FloatImage colour = downsampleToMaxSide(toFloat(gray ? firstChannel(E.image) : E.image), o.exemplarSize);
    FloatImage full(colour.width, colour.height, C_);
    for (int y = 0; y < colour.height; ++y)
      for (int x = 0; x < colour.width; ++x)
        for (int ch = 0; ch < colourC_; ++ch) full.at(x, y, ch) = colour.at(x, y, ch);
    if (feature) {
      if (E.feature->width != E.image.width || E.feature->height != E.image.height)
        fail("the feature mask is {}x{} but its exemplar is {}x{} (--feature)", E.feature->width, E.feature->height,
             E.image.width, E.image.height);
      FloatImage m = downsampleToMaxSide(toFloat(*E.feature), o.exemplarSize);
      Image2D bin(m.width, m.height, 1);
      for (int y = 0; y < m.height; ++y)
        for (int x = 0; x < m.width; ++x) bin.at(x, y, 0) = m.at(x, y, 0) > 127.5f ? 255 : 0;
      FloatImage sd = signedDistance(bin);
      for (int y = 0; y < m.height; ++y)
        for (int x = 0; x < m.width; ++x) full.at(x, y, colourC_) = sd.at(x, y, 0);
    }
    if (e == 0) finestSize_ = {full.width, full.height};
    std::vector<FloatImage> pyr(L);
    pyr[L - 1] = std::move(full);
    for (int l = L - 2; l >= 0; --l) pyr[l] = pyramidDown(pyr[l + 1]);
    std::vector<FloatImage> tr;
    if (E.transition) {
      if (E.transition->width != E.image.width || E.transition->height != E.image.height)
        fail("the transition image is {}x{} but its exemplar is {}x{}", E.transition->width, E.transition->height,
             E.image.width, E.image.height);
      tr.resize(L);
      tr[L - 1] = downsampleToMaxSide(*E.transition, o.exemplarSize);
      for (int l = L - 2; l >= 0; --l) tr[l] = pyramidDown(tr[l + 1]);
      hasTransition_[e] = true;
    }
    for (int l = 0; l < L; ++l) {
      if (feature) {  // distance in level pixels, scaled to 8-bit units per neighbourhood
        const double s = 255.0 / (o.taps * double(1 << (L - 1 - l)));
        const float cap = 255.0f;
        for (int y = 0; y < pyr[l].height; ++y)
          for (int x = 0; x < pyr[l].width; ++x) {
            float& f = pyr[l].at(x, y, colourC_);
            f = std::clamp(static_cast<float>(f * s), -cap, cap);
          }
      }
      ExemplarLevelOptions lo;  // PCA to 95 %, at most 32 dimensions, 4 k-coherence partners
      lo.taps = o.taps;
      lo.coherenceSeparation = o.taps / 2;
      if (pyr[l].width < o.taps || pyr[l].height < o.taps)
        fail("exemplar {} is {}x{} at pyramid level {}, smaller than --taps {}: use fewer --levels or a larger "
             "--exemplar-size",
             e, pyr[l].width, pyr[l].height, l, o.taps);
      levels_[e].push_back(buildExemplarLevel(pyr[l], lo));
      if (!tr.empty()) levels_[e].back().transition = tr[l].v;
    }
    own_.emplace_back();
    for (int l = 0; l < L; ++l) own_.back().push_back(ownFigure(levels_[e][l], o.taps));
    progress.update("exemplars", double(e + 1) / list.size());
  }
}

}  // namespace anatex::synth::engine
