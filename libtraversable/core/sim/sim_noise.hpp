#pragma once
// Counter-based randomness for the simulator. Every random number is a pure function of
// (seed, frame, stream, pixel): frames are identical whatever the thread split or the order in
// which they are rendered (seek), which a sequential generator could not give.
#include <cmath>
#include <cstdint>

namespace trav::sim {

// SplitMix64 finaliser (Steele, Lea & Flood 2014): a bijective 64-bit mix with full avalanche.
inline std::uint64_t mix64(std::uint64_t z) {
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

// 32-bit integer hash with low bias (two multiply-xorshift rounds); used for texture lattices.
inline std::uint32_t hash32(std::uint32_t x) {
  x ^= x >> 16;
  x *= 0x7feb352dU;
  x ^= x >> 15;
  x *= 0x846ca68bU;
  x ^= x >> 16;
  return x;
}

// Lattice hash: one mixing round over a linear combination with odd constants (the texture
// lattices are small, so this is free of visible repetition and half the cost of nesting).
inline std::uint32_t hash2(std::int32_t i, std::int32_t j, std::uint32_t seed) {
  return hash32(static_cast<std::uint32_t>(i) * 0x8da6b343U +
                static_cast<std::uint32_t>(j) * 0xd8163841U + seed * 0xcb1ab31fU);
}

// Key of one random stream of one frame.
inline std::uint64_t stream_key(std::uint64_t seed, std::uint64_t frame, std::uint64_t stream) {
  return mix64(mix64(seed ^ 0x5851f42d4c957f2dULL) + mix64(frame * 0x9e3779b97f4a7c15ULL + stream));
}

inline double to_unit(std::uint64_t h) {
  return static_cast<double>(h >> 11) * (1.0 / 9007199254740992.0);
}

// Uniform in [0, 1) for item `i` of the stream `key`.
inline double uniform(std::uint64_t key, std::uint64_t i) {
  return to_unit(mix64(key + i * 0x9e3779b97f4a7c15ULL));
}

// Standard normal (Box-Muller on two 32-bit halves of one hash).
inline double gaussian(std::uint64_t key, std::uint64_t i) {
  const std::uint64_t h = mix64(key + i * 0x9e3779b97f4a7c15ULL);
  const double u1 = (static_cast<double>(h >> 32) + 0.5) * (1.0 / 4294967296.0);
  const double u2 = static_cast<double>(h & 0xffffffffULL) * (1.0 / 4294967296.0);
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586 * u2);
}

// Cheap approximately normal value (Irwin-Hall sum of four 16-bit uniforms, unit variance, range
// +-3.46): good enough for pixel sensor noise, three times cheaper than Box-Muller.
inline float fast_gaussian(std::uint64_t h) {
  const float s =
      static_cast<float>((h & 0xffff) + ((h >> 16) & 0xffff) + ((h >> 32) & 0xffff) + (h >> 48));
  return (s * (1.0f / 65536.0f) - 2.0f) * 1.7320508f;
}

// Smooth value noise in [-1, 1]: bilinear (smoothstep-weighted) interpolation of hashed lattice
// values.
inline float value_noise(double x, double y, std::uint32_t seed) {
  const double fx = std::floor(x), fy = std::floor(y);
  const auto ix = static_cast<std::int32_t>(fx), iy = static_cast<std::int32_t>(fy);
  float tx = static_cast<float>(x - fx), ty = static_cast<float>(y - fy);
  tx = tx * tx * (3.f - 2.f * tx);
  ty = ty * ty * (3.f - 2.f * ty);
  constexpr float k = 1.0f / 2147483648.0f;
  const float a = static_cast<float>(hash2(ix, iy, seed)) * k;
  const float b = static_cast<float>(hash2(ix + 1, iy, seed)) * k;
  const float c = static_cast<float>(hash2(ix, iy + 1, seed)) * k;
  const float d = static_cast<float>(hash2(ix + 1, iy + 1, seed)) * k;
  const float top = a + (b - a) * tx, bottom = c + (d - c) * tx;
  return top + (bottom - top) * ty - 1.0f;
}

}  // namespace trav::sim
