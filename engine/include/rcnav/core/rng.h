// rcnav/core/rng.h — counter-based random numbers.
//
// Every random number in rcnav is a pure function of a key and a counter. A key is made from the
// user's seed and the coordinates of the draw (stream, reservoir, robot, step, ...), so a draw
// never depends on the order in which work items run, on the number of threads or on the batch a
// robot or a sequence was put in. Never use std::rand, Eigen::Random or a shared engine.
//
//   RngStream rng(make_key(seed, kStreamSensorNoise, robot, step));
//   double n = rng.normal();
//
// The mixing function is SplitMix64's finaliser (Steele, Lea, Flood 2014); uniform doubles take
// the top 53 bits; normals use the Box–Muller transform (both values of a pair are used).
#pragma once

#include <cmath>
#include <cstdint>

namespace rcnav {

inline constexpr std::uint64_t mix64(std::uint64_t z) {
  z += 0x9E3779B97F4A7C15ull;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

// Key for the draw coordinates (seed, a, b, c, d); distinct tuples give unrelated keys.
inline constexpr std::uint64_t make_key(std::uint64_t seed, std::uint64_t a = 0, std::uint64_t b = 0,
                                        std::uint64_t c = 0, std::uint64_t d = 0) {
  std::uint64_t k = mix64(seed ^ 0x5851F42D4C957F2Dull);
  k = mix64(k ^ (a * 0xD6E8FEB86659FD93ull));
  k = mix64(k ^ (b * 0xA0761D6478BD642Full));
  k = mix64(k ^ (c * 0xE7037ED1A0B428DBull));
  k = mix64(k ^ (d * 0x8EBC6AF09C88C6E3ull));
  return k;
}

class RngStream {
 public:
  explicit RngStream(std::uint64_t key) : key_(key) {}

  // the i-th 64-bit word of this stream, without advancing it
  std::uint64_t at(std::uint64_t i) const { return mix64(key_ ^ mix64(i)); }

  std::uint64_t next_u64() { return at(counter_++); }
  // uniform in [0, 1)
  double uniform() { return static_cast<double>(next_u64() >> 11) * 0x1.0p-53; }
  // uniform in [lo, hi)
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
  // uniform integer in [0, n), n > 0 (Lemire's multiply-shift; bias < 2^-64 * n)
  std::uint64_t below(std::uint64_t n) {
    return static_cast<std::uint64_t>((static_cast<unsigned __int128>(next_u64()) * n) >> 64);
  }
  // standard normal
  double normal() {
    if (has_spare_) {
      has_spare_ = false;
      return spare_;
    }
    double u1 = (static_cast<double>(next_u64() >> 11) + 0.5) * 0x1.0p-53;  // (0, 1)
    double u2 = uniform();
    double r = std::sqrt(-2.0 * std::log(u1));
    double a = 6.283185307179586 * u2;
    spare_ = r * std::sin(a);
    has_spare_ = true;
    return r * std::cos(a);
  }
  double normal(double mean, double sigma) { return mean + sigma * normal(); }

  std::uint64_t counter() const { return counter_; }

 private:
  std::uint64_t key_;
  std::uint64_t counter_ = 0;
  double spare_ = 0.0;
  bool has_spare_ = false;
};

}  // namespace rcnav
