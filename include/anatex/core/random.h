#pragma once
// Counter-based random numbers: every draw is a pure function of (seed, keys...),
// so results do not depend on thread count or evaluation order (pbrt-v4's idea).
#include <cstdint>

namespace anatex {

// SplitMix64 finaliser.
inline std::uint64_t mix64(std::uint64_t z) {
  z += 0x9e3779b97f4a7c15ULL;
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

inline std::uint64_t hashKeys(std::uint64_t seed) { return mix64(seed); }
template <class... Rest>
std::uint64_t hashKeys(std::uint64_t seed, std::uint64_t k, Rest... rest) {
  return hashKeys(mix64(seed ^ (k + 0x632be59bd9b4e019ULL)), static_cast<std::uint64_t>(rest)...);
}

// Uniform double in [0, 1).
template <class... Keys>
double uniform01(std::uint64_t seed, Keys... keys) {
  return static_cast<double>(hashKeys(seed, static_cast<std::uint64_t>(keys)...) >> 11) * 0x1.0p-53;
}

// Uniform integer in [0, n).
template <class... Keys>
std::uint64_t uniformInt(std::uint64_t n, std::uint64_t seed, Keys... keys) {
  return hashKeys(seed, static_cast<std::uint64_t>(keys)...) % n;
}

// Standard normal draw (Box-Muller on two counter-based uniforms).
template <class... Keys>
double normal01(std::uint64_t seed, Keys... keys) {
  double u1 = uniform01(seed, 1, static_cast<std::uint64_t>(keys)...);
  double u2 = uniform01(seed, 2, static_cast<std::uint64_t>(keys)...);
  if (u1 < 1e-300) u1 = 1e-300;
  return __builtin_sqrt(-2.0 * __builtin_log(u1)) * __builtin_cos(6.283185307179586 * u2);
}

}  // namespace anatex
