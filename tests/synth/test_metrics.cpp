// Tests of the solid-texture metrics on known cases.
#include <gtest/gtest.h>

#include <cmath>

#include "anatex/core/random.h"
#include "anatex/synth/metrics.h"

using namespace anatex;
using namespace anatex::synth;

namespace {
Image2D structured(int w, int h) {
  Image2D img(w, h, 1);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      double v = 128 + 50 * std::sin(x * 0.7) * std::cos(y * 0.45) + 40 * (uniform01(5, x, y) - 0.5);
      img.at(x, y, 0) = static_cast<std::uint8_t>(std::clamp(v, 0.0, 255.0));
    }
  return img;
}

MetricsOptions fastOptions() {
  MetricsOptions o;
  o.exemplarSize = 0;
  o.spacings = {1, 2};
  o.samplesPerOrientation = 600;
  o.exemplarSamples = 300;
  o.annEps = 0.f;
  return o;
}

// V(x, y, z) = E(x, y): every z slice is the exemplar, D slices; and the mask of centres
// whose neighbourhoods (spacing <= 2) stay inside the exemplar's extent.
struct Stack {
  Volume<std::uint8_t> volume, mask;
};
Stack stackAlongZ(const Image2D& ex, int D) {
  Grid g;
  g.size = {ex.width, ex.height, D};
  Stack st{Volume<std::uint8_t>(g), Volume<std::uint8_t>(g, 0)};
  for (int z = 0; z < D; ++z)
    for (int y = 0; y < ex.height; ++y)
      for (int x = 0; x < ex.width; ++x) {
        st.volume.at(x, y, z) = ex.at(x, y, 0);
        st.mask.at(x, y, z) = x >= 8 && y >= 8 && x < ex.width - 8 && y < ex.height - 8;
      }
  return st;
}
}  // namespace

TEST(SynthMetrics, StackedExemplarHasZeroEnergyInItsOwnPlane) {
  const int W = 40, H = 40, D = 24;
  Image2D ex = structured(W, H);
  const Stack st = stackAlongZ(ex, D);
  const Volume<std::uint8_t>& v = st.volume;
  const Volume<std::uint8_t>& mask = st.mask;
  MetricsOptions o = fastOptions();
  nlohmann::json m = computeMetrics(toSamples(v), {&ex, &ex, &ex}, o, &mask);
  for (const char* s : {"1", "2"}) {
    EXPECT_LT(m["energy"][s]["z"].get<double>(), 1e-3) << s;
    EXPECT_GT(m["energy"][s]["x"].get<double>(), 5.0) << s;   // constant along z: unlike E
    EXPECT_GT(m["energy"][s]["oblique_xy"].get<double>(), 1.0) << s;
    EXPECT_GE(m["completeness"][s]["exemplar_own"].get<double>(), 0.0);
    EXPECT_LT(m["completeness"][s]["solid_to_exemplar"].get<double>(),
              m["completeness"][s]["exemplar_own"].get<double>());
  }
  EXPECT_NEAR(m["histogram"]["l1"][0].get<double>(), 0.0, 0.25);
  EXPECT_GT(m["coverage"]["1"]["fraction_used"].get<double>(), 0.0);
  // Constant along z: every z neighbour pair is equal, and there is no z difference.
  EXPECT_DOUBLE_EQ(m["gradient"]["z"]["equal_fraction"].get<double>(), 1.0);
  EXPECT_DOUBLE_EQ(m["gradient"]["z"]["mean"].get<double>(), 0.0);
  EXPECT_LT(m["gradient"]["x"]["equal_fraction"].get<double>(), 0.2);
  EXPECT_NEAR(m["gradient"]["x"]["mean"].get<double>(), m["gradient"]["exemplar_columns"].get<double>(),
              0.15 * m["gradient"]["exemplar_columns"].get<double>());
  // sharpness: x differences are the exemplar's column differences (ratio about 1), z has none.
  EXPECT_NEAR(m["gradient"]["x"]["sharpness"].get<double>(), 1.0, 0.15);
  EXPECT_DOUBLE_EQ(m["gradient"]["z"]["sharpness"].get<double>(), 0.0);
  // The same stack blurred in its plane (3 x 3 box) loses fine contrast: sharpness falls.
  Volume<std::uint8_t> blurred = v;
  for (int z = 0; z < D; ++z)
    for (int y = 1; y < H - 1; ++y)
      for (int x = 1; x < W - 1; ++x) {
        int acc = 0;
        for (int dy = -1; dy <= 1; ++dy)
          for (int dx = -1; dx <= 1; ++dx) acc += v.at(x + dx, y + dy, z);
        blurred.at(x, y, z) = static_cast<std::uint8_t>((acc + 4) / 9);
      }
  nlohmann::json mb = computeMetrics(toSamples(blurred), {&ex, &ex, &ex}, o, &mask);
  for (const char* a : {"x", "y"})
    EXPECT_LT(mb["gradient"][a]["sharpness"].get<double>(), 0.75 * m["gradient"][a]["sharpness"].get<double>()) << a;
}

// Line strength (structure tensor): parallel stripes score about 1. The stack of the
// stripes along z has the exemplar's own figure on its z slices (the same pixels, the
// same borders), and its x and y slices are constant along z: perfect lines, along a slice
// axis; with a mask, its border does not count. A solid of
// independent noise has no lines, far below the stripes.
TEST(SynthMetrics, LinesMeasureOrientedStructure) {
  const int W = 40, H = 40, D = 24;
  Image2D stripes(W, H, 1);
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x)
      stripes.at(x, y, 0) = static_cast<std::uint8_t>(std::lround(128 + 100 * std::sin(2 * M_PI * (x * 0.866 + y * 0.5) / 6)));
  const Stack st = stackAlongZ(stripes, D);
  MetricsOptions o = fastOptions();
  const nlohmann::json m = computeMetrics(toSamples(st.volume), {&stripes, &stripes, &stripes}, o);
  Volume<std::uint8_t> noise = st.volume;
  for (std::size_t v = 0; v < noise.size(); ++v) noise.data[v] = static_cast<std::uint8_t>(uniformInt(256, 9, v));
  const nlohmann::json mn = computeMetrics(toSamples(noise), {&stripes, &stripes, &stripes}, o);
  for (const char* s : {"1", "2"}) {
    const nlohmann::json& l = m["lines"][s];
    EXPECT_GT(l["z"]["exemplar"].get<double>(), 0.9) << s;
    EXPECT_NEAR(l["z"]["solid"].get<double>(), l["z"]["exemplar"].get<double>(), 1e-12) << s;
    EXPECT_NEAR(l["z"]["ratio"].get<double>(), 1.0, 1e-12) << s;
    EXPECT_GT(l["x"]["solid"].get<double>(), 0.999) << s;
    EXPECT_GT(l["y"]["solid"].get<double>(), 0.999) << s;
    // The stripes run at 30 degrees to the axes; the columns of the x slices along z.
    EXPECT_LT(l["z"]["exemplar_axis_aligned"].get<double>(), 0.05) << s;
    EXPECT_DOUBLE_EQ(l["x"]["solid_axis_aligned"].get<double>(), 1.0) << s;
    for (const char* a : {"x", "y", "z"}) EXPECT_LT(mn["lines"][s][a]["ratio"].get<double>(), 0.5) << s << a;
    EXPECT_LT(mn["lines"][s]["ratio_mean"].get<double>(), 0.5) << s;
  }
  // Inside a mask, with zeros outside it: the mask's straight border is no line.
  Volume<std::uint8_t> cut = st.volume;
  for (std::size_t v = 0; v < cut.size(); ++v)
    if (!st.mask.data[v]) cut.data[v] = 0;
  const nlohmann::json mm = computeMetrics(toSamples(cut), {&stripes, &stripes, &stripes}, o, &st.mask);
  for (const char* s : {"1", "2"}) {
    EXPECT_LT(mm["lines"][s]["z"]["solid_axis_aligned"].get<double>(), 0.05) << s;
    EXPECT_NEAR(mm["lines"][s]["z"]["ratio"].get<double>(), 1.0, 0.02) << s;
  }
  // A free orientation has no line figure.
  const nlohmann::json mz = computeMetrics(toSamples(st.volume), {nullptr, nullptr, &stripes}, o);
  EXPECT_FALSE(mz["lines"]["1"].contains("x"));
  EXPECT_NEAR(mz["lines"]["1"]["ratio_mean"].get<double>(), 1.0, 1e-12);
}

// Only the z orientation judged (x and y free, as `anatex synth --axes z` leaves them): the
// stack of the exemplar along z is then a perfect solid. The free slices' figures are
// absent, the obliques judged by z's exemplar stay, and sharpness exists only for x and y
// (z lies only in the free x and y slices).
TEST(SynthMetrics, FreeOrientationsAreNotJudged) {
  Image2D ex = structured(40, 40);
  const Stack st = stackAlongZ(ex, 24);
  const Volume<std::uint8_t>& v = st.volume;
  const Volume<std::uint8_t>& mask = st.mask;
  const MetricsOptions o = fastOptions();
  const nlohmann::json all = computeMetrics(toSamples(v), {&ex, &ex, &ex}, o, &mask);
  const nlohmann::json m = computeMetrics(toSamples(v), {nullptr, nullptr, &ex}, o, &mask);
  for (const char* s : {"1", "2"}) {
    const nlohmann::json& e = m["energy"][s];
    EXPECT_FALSE(e.contains("x")) << s;
    EXPECT_FALSE(e.contains("y")) << s;
    EXPECT_FALSE(e.contains("oblique_xy")) << s;  // judged by x's exemplar
    EXPECT_TRUE(e.contains("oblique_xz") && e.contains("oblique_yz")) << s;
    // The mean is over the judged axis alone: the stack's z energy, about 0, where all
    // three orientations give the x and y slices' mismatch.
    EXPECT_LT(e["axes_mean"].get<double>(), 1e-3) << s;
    EXPECT_GT(all["energy"][s]["axes_mean"].get<double>(), 3.0) << s;
    EXPECT_DOUBLE_EQ(e["z"].get<double>(), all["energy"][s]["z"].get<double>()) << s;
    // Spectrum of the z slices alone: the exemplar's own covariance, nearly.
    EXPECT_LT(m["spectrum"][s]["axes"].get<double>(), all["spectrum"][s]["axes"].get<double>()) << s;
    EXPECT_TRUE(m["spectrum"][s]["oblique"].is_number()) << s;
  }
  EXPECT_NEAR(m["gradient"]["x"]["sharpness"].get<double>(), 1.0, 0.15);
  EXPECT_NEAR(m["gradient"]["y"]["sharpness"].get<double>(), 1.0, 0.15);
  EXPECT_FALSE(m["gradient"]["z"].contains("sharpness"));
  EXPECT_NEAR(m["gradient"]["sharpness_mean"].get<double>(), 1.0, 0.15);
  EXPECT_TRUE(all["gradient"]["z"].contains("sharpness"));
  // Edges of the z slices only.
  EXPECT_FALSE(m["axis_aligned_edges"]["1"].contains("x"));
  EXPECT_TRUE(m["axis_aligned_edges"]["1"].contains("z"));
  // y alone has no oblique slice: no oblique figures, rather than made-up ones.
  const nlohmann::json my = computeMetrics(toSamples(v), {nullptr, &ex, nullptr}, o, &mask);
  EXPECT_TRUE(my["energy"]["1"]["oblique_mean"].is_null());
  EXPECT_TRUE(my["spectrum"]["1"]["oblique"].is_null());
  EXPECT_THROW(computeMetrics(toSamples(v), {nullptr, nullptr, nullptr}, o, &mask), Error);
}

// A solid of 4 x 4 x 4 blocks of constant value (plus a little noise), the blocks starting
// at even coordinates as synthesis windows do: its differences sit on the odd edges
// (3 -> 4, 7 -> 8, ...), and its strong edges are axis-aligned.
TEST(SynthMetrics, BlockSolidHasLatticeSeams) {
  Image2D ex = structured(40, 40);
  Grid g;
  g.size = {32, 32, 32};
  Volume<std::uint8_t> v(g);
  for (int z = 0; z < 32; ++z)
    for (int y = 0; y < 32; ++y)
      for (int x = 0; x < 32; ++x) {
        double b = 40 + 170 * uniform01(9, x / 4, y / 4, z / 4), n = 6 * (uniform01(10, x, y, z) - 0.5);
        v.at(x, y, z) = static_cast<std::uint8_t>(std::clamp(b + n, 0.0, 255.0));
      }
  MetricsOptions o = fastOptions();
  o.periodic = true;
  nlohmann::json m = computeMetrics(toSamples(v), {&ex, &ex, &ex}, o);
  for (const char* a : {"x", "y", "z"}) {
    EXPECT_GT(m["gradient"][a]["parity_ratio"].get<double>(), 5.0) << a;
    EXPECT_GT(m["gradient"][a]["odd_edges"].get<double>(), m["gradient"][a]["even_edges"].get<double>()) << a;
  }
  EXPECT_GT(m["gradient"]["parity_worst"].get<double>(), 5.0);
  EXPECT_GT(m["axis_aligned_edges"]["1"]["solid"].get<double>(), 0.6);
  EXPECT_GT(m["axis_aligned_edges"]["1"]["ratio"].get<double>(), 1.1);  // this exemplar has many itself
  EXPECT_GT(m["axis_aligned_edges"]["1"]["exemplar"].get<double>(), 0.0);
}

TEST(SynthMetrics, ConstantSolidScoresBadlyOnCompletenessAndSpectrum) {
  const int W = 40, H = 40;
  Image2D ex = structured(W, H);
  Grid g;
  g.size = {24, 24, 24};
  double mean = 0;
  for (auto p : ex.pixels) mean += p;
  mean /= ex.pixels.size();
  Volume<std::uint8_t> flat(g, static_cast<std::uint8_t>(std::lround(mean)));
  nlohmann::json m = computeMetrics(toSamples(flat), {&ex, &ex, &ex}, fastOptions());
  EXPECT_GT(m["completeness"]["1"]["ratio"].get<double>(), 1.5);
  EXPECT_GT(m["spectrum"]["1"]["axes"].get<double>(), 0.9);  // no covariance at all
  EXPECT_NEAR(m["histogram"]["std_deviation_pct"][0].get<double>(), -100.0, 1e-6);
  EXPECT_LT(m["coverage"]["1"]["fraction_used"].get<double>(), 0.5);
  EXPECT_DOUBLE_EQ(m["gradient"]["sharpness_mean"].get<double>(), 0.0);
}

TEST(SynthMetrics, ValidatesInput) {
  Image2D ex = structured(40, 40);
  Image2D rgb(40, 40, 3);
  Grid g;
  g.size = {16, 16, 16};
  Volume<std::uint8_t> v(g, 100);
  EXPECT_THROW(computeMetrics(toSamples(v), {&rgb, &rgb, &rgb}, fastOptions()), Error);
  MetricsOptions bad = fastOptions();
  bad.spacings = {};
  EXPECT_THROW(computeMetrics(toSamples(v), {&ex, &ex, &ex}, bad), Error);
}
