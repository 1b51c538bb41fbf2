#pragma once
// Private: the seeded generator of the RANSAC stages (safety rule 3: same seed, same output).
#include <cstdint>

namespace trav::detail {

// splitmix64 (Steele, Lea, Flood 2014). Hand-written rather than <random>: std::mt19937_64 is
// portable but its distributions (uniform_int_distribution) are implementation-defined, so the same
// seed would give different planes with libstdc++ and libc++; a 64-bit state also keeps the stage
// object free of a mutable engine (the generator lives on the stack of each call).
struct SplitMix64 {
  std::uint64_t s;
  std::uint64_t next() {
    std::uint64_t z = (s += 0x9e3779b97f4a7c15ULL);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    return z ^ (z >> 31);
  }
  // Uniform in [0, n) by Lemire's multiply-shift on the top 32 bits (bias < n / 2^32, negligible).
  std::uint32_t below(std::uint32_t n) {
    return static_cast<std::uint32_t>(((next() >> 32) * static_cast<std::uint64_t>(n)) >> 32);
  }
};

}  // namespace trav::detail
