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

// cos(2 pi u) and sin(2 pi u) for u in [0, 1), each within 2.5e-16 of the true value (tested),
// at about a third of std::cos's cost: u = q / 4 + r exactly with |r| <= 1/8, and both are
// +-cos or +-sin of x = 2 pi r, |x| <= pi / 4, by fdlibm's kernel polynomials (k_cos.c,
// k_sin.c; Sun Microsystems 1993), without branches on the quadrant.
inline void CosSinTwoPi(double u, double* cosine, double* sine) {
  const int quadrant = static_cast<int>(4.0 * u + 0.5);  // the nearest quarter turn, 0..4
  const double r = u - 0.25 * quadrant;                  // exact
  const double x = (2.0 * std::numbers::pi) * r, z = x * x;
  const double cos_x =
      1.0 - (0.5 * z -
             z * z * (4.16666666666666019037e-02 +
                      z * (-1.38888888888741095749e-03 +
                           z * (2.48015872894767294178e-05 +
                                z * (-2.75573143513906633035e-07 +
                                     z * (2.08757232129817482790e-09 +
                                          z * -1.13596475577881948265e-11))))));
  const double sin_x =
      x + x * z * (-1.66666666666666324348e-01 +
                   z * (8.33333333332248946124e-03 +
                        z * (-1.98412698298579493134e-04 +
                             z * (2.75573137070700676789e-06 +
                                  z * (-2.50507602534068634195e-08 +
                                       z * 1.58969099521155010221e-10)))));
  // Quadrants 0..3 (4 = 0): cos(2 pi u) = cos x, -sin x, -cos x, sin x;
  // sin(2 pi u) = sin x, cos x, -sin x, -cos x.
  const bool odd = (quadrant & 1) != 0;
  const double c = odd ? sin_x : cos_x, s = odd ? cos_x : sin_x;
  *cosine = ((quadrant + 1) & 2) != 0 ? -c : c;
  *sine = (quadrant & 2) != 0 ? -s : s;
}

inline double CosTwoPi(double u) {
  double cosine, sine;
  CosSinTwoPi(u, &cosine, &sine);
  return cosine;
}

// A standard normal deviate from two hashes (Box-Muller, its cosine half).
inline double Normal(uint64_t bits_a, uint64_t bits_b) {
  const double u1 = 1.0 - UnitDouble(bits_a);  // (0, 1]
  const double u2 = UnitDouble(bits_b);
  return std::sqrt(-2.0 * std::log(u1)) * CosTwoPi(u2);
}

// Both outputs of one Box-Muller draw: two independent standard normal deviates, r cos(2 pi u2)
// (= Normal(bits_a, bits_b), bit for bit) and r sin(2 pi u2), r = sqrt(-2 ln u1) (Box and
// Muller, Ann. Math. Stat. 29, 1958): one log and one square root for two deviates.
inline void NormalPair(uint64_t bits_a, uint64_t bits_b, double* first, double* second) {
  const double u1 = 1.0 - UnitDouble(bits_a);  // (0, 1]
  const double radius = std::sqrt(-2.0 * std::log(u1));
  double cosine, sine;
  CosSinTwoPi(UnitDouble(bits_b), &cosine, &sine);
  *first = radius * cosine;
  *second = radius * sine;
}

}  // namespace footscan::render_random
