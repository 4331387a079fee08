#include "anatex/synth/colour_transfer.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include <Eigen/Dense>

#include "anatex/core/error.h"

namespace anatex::synth {

namespace {
const Eigen::Matrix3d kRgbToLms = (Eigen::Matrix3d() << 0.3811, 0.5783, 0.0402, 0.1967, 0.7244, 0.0782, 0.0241,
                                   0.1288, 0.8444)
                                      .finished();
Eigen::Matrix3d lmsToLab() {
  Eigen::Matrix3d a = Eigen::Vector3d(1 / std::sqrt(3.0), 1 / std::sqrt(6.0), 1 / std::sqrt(2.0)).asDiagonal();
  Eigen::Matrix3d b;
  b << 1, 1, 1, 1, 1, -2, 1, -1, 0;
  return a * b;
}

std::vector<Eigen::Vector3d> toLab(const Image2D& img) {
  static const Eigen::Matrix3d M = lmsToLab();
  std::vector<Eigen::Vector3d> out(static_cast<std::size_t>(img.width) * img.height);
  for (std::size_t p = 0; p < out.size(); ++p) {
    Eigen::Vector3d rgb(img.pixels[3 * p], img.pixels[3 * p + 1], img.pixels[3 * p + 2]);
    Eigen::Vector3d lms = kRgbToLms * ((rgb.array() + 1.0) / 256.0).matrix();  // +1: no log(0)
    out[p] = M * lms.array().log10().matrix();
  }
  return out;
}

void stats(const std::vector<Eigen::Vector3d>& v, Eigen::Vector3d& mean, Eigen::Vector3d& sd) {
  mean.setZero();
  for (const auto& x : v) mean += x;
  mean /= static_cast<double>(v.size());
  sd.setZero();
  for (const auto& x : v) sd += (x - mean).cwiseAbs2();
  sd = (sd / static_cast<double>(v.size())).cwiseSqrt();
}
}  // namespace

Image2D transferColours(const Image2D& source, const Image2D& target) {
  if (source.channels != target.channels)
    fail("colour transfer: exemplars have {} and {} channels; give both gray or both RGB", source.channels,
         target.channels);
  if (source.pixels.empty() || target.pixels.empty()) fail("colour transfer: empty exemplar");
  Image2D out = source;
  if (source.channels == 1 || source.channels == 2) {
    auto ms = [](const Image2D& im) {
      double m = 0, s = 0;
      std::size_t n = static_cast<std::size_t>(im.width) * im.height;
      for (std::size_t p = 0; p < n; ++p) m += im.pixels[p * im.channels];
      m /= n;
      for (std::size_t p = 0; p < n; ++p) s += std::pow(im.pixels[p * im.channels] - m, 2);
      return std::pair<double, double>(m, std::sqrt(s / n));
    };
    auto [m0, s0] = ms(source);
    auto [m1, s1] = ms(target);
    double k = s0 > 1e-9 ? s1 / s0 : 1.0;
    std::size_t n = static_cast<std::size_t>(source.width) * source.height;
    for (std::size_t p = 0; p < n; ++p)
      out.pixels[p * out.channels] =
          static_cast<std::uint8_t>(std::clamp(std::lround(m1 + (source.pixels[p * source.channels] - m0) * k), 0L, 255L));
    return out;
  }
  if (source.channels != 3 && source.channels != 4) fail("colour transfer: unsupported channel count {}", source.channels);
  auto rgbOnly = [](const Image2D& im) {
    if (im.channels == 3) return im;
    Image2D o(im.width, im.height, 3);
    for (std::size_t p = 0; p < static_cast<std::size_t>(im.width) * im.height; ++p)
      for (int c = 0; c < 3; ++c) o.pixels[3 * p + c] = im.pixels[4 * p + c];
    return o;
  };
  Image2D s3 = rgbOnly(source), t3 = rgbOnly(target);
  auto ls = toLab(s3), lt = toLab(t3);
  Eigen::Vector3d ms, ss, mt, st;
  stats(ls, ms, ss);
  stats(lt, mt, st);
  static const Eigen::Matrix3d toLmsLog = lmsToLab().inverse();
  static const Eigen::Matrix3d toRgb = kRgbToLms.inverse();
  for (std::size_t p = 0; p < ls.size(); ++p) {
    Eigen::Vector3d lab;
    for (int c = 0; c < 3; ++c) lab[c] = mt[c] + (ls[p][c] - ms[c]) * (ss[c] > 1e-12 ? st[c] / ss[c] : 1.0);
    Eigen::Vector3d lms = (toLmsLog * lab).unaryExpr([](double x) { return std::pow(10.0, x); });
    Eigen::Vector3d rgb = toRgb * lms * 256.0 - Eigen::Vector3d::Ones();
    for (int c = 0; c < 3; ++c)
      out.pixels[p * out.channels + c] = static_cast<std::uint8_t>(std::clamp(std::lround(rgb[c]), 0L, 255L));
  }
  return out;
}

}  // namespace anatex::synth
