// Counter-based random numbers for the renderer: every random choice (sample jitter, sensor
// noise) is a hash of (seed, camera, pixel, sample, stream), so an image does not depend on
// how the pixels were split among threads, and a seed reproduces it bit for bit.
// The mixing function is splitmix64's finaliser (Steele, Lea, Flood, "Fast splittable
// pseudorandom number generators", OOPSLA 2014).
#pragma once

#include <cmath>
#include <cstdint>
#include <numbers>

namespace footscan::render_random {

inline uint64_t Mix(uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

inline uint64_t Hash(uint64_t a, uint64_t b) { return Mix(a ^ Mix(b)); }
inline uint64_t Hash(uint64_t a, uint64_t b, uint64_t c) { return Hash(Hash(a, b), c); }
inline uint64_t Hash(uint64_t a, uint64_t b, uint64_t c, uint64_t d) {
  return Hash(Hash(a, b, c), d);
}

// Uniform in [0, 1) from the top 53 bits.
inline double UnitDouble(uint64_t bits) {
  return static_cast<double>(bits >> 11) * (1.0 / 9007199254740992.0);
}

// A standard normal deviate from two hashes (Box-Muller).
inline double Normal(uint64_t bits_a, uint64_t bits_b) {
  const double u1 = 1.0 - UnitDouble(bits_a);  // (0, 1]
  const double u2 = UnitDouble(bits_b);
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * std::numbers::pi * u2);
}

}  // namespace footscan::render_random
