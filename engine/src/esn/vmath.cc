// Vectorisable tanh and normal draws (see vmath.h for the methods and their accuracy).
#include "rcnav/esn/vmath.h"

#include <algorithm>
#include <array>
#include <bit>
#include <cstring>
#include <type_traits>
#include <utility>

#include <Eigen/Core>

namespace rcnav::vmath {
namespace {

// Coefficients of Lambert's continued fraction truncated at depth D, as tanh x = x P(s) / Q(s),
// s = x^2. Backwards: f_D = 2D+1, f_k = (2k+1) + s / f_{k+1}; with f_k = p_k / q_k:
// p_k = (2k+1) p_{k+1} + s q_{k+1}, q_k = p_{k+1}; then tanh x = x / f_0 = x q_0 / p_0.
// All coefficients are positive.
template <int D>
struct TanhCf {
  static constexpr int kDeg = D / 2 + 1;  // enough room for both polynomials
  std::array<double, kDeg + 1> num{};     // P, ascending powers of s
  std::array<double, kDeg + 1> den{};     // Q
  constexpr TanhCf() {
    std::array<double, kDeg + 1> p{}, q{};
    p[0] = 2.0 * D + 1.0;
    q[0] = 1.0;
    for (int k = D - 1; k >= 0; --k) {
      std::array<double, kDeg + 1> np{};
      for (int i = 0; i <= kDeg; ++i) np[i] = (2.0 * k + 1.0) * p[i];
      for (int i = 0; i < kDeg; ++i) np[i + 1] += q[i];
      q = p;
      p = np;
    }
    num = q;
    den = p;
  }
};

// double: depth 26 (truncation error 2.5e-15 on |x| <= 19.5; tanh rounds to +-1 beyond)
constexpr TanhCf<26> kCfD;

// Horner's steps k = K-2 .. 0 of P and Q as one unrolled expression (a fold, no loop): with an
// inner loop, even under `#pragma GCC unroll`, GCC 12 left the element loop scalar ("control flow
// in loop"), 25 ns per element at N = 800. Same operations in the same order as the loop.
template <const auto& Cf, int... I>
inline void horner(double s, double& p, double& q, std::integer_sequence<int, I...>) {
  constexpr int K = static_cast<int>(Cf.num.size());
  ((p = p * s + Cf.num[K - 2 - I], q = q * s + Cf.den[K - 2 - I]), ...);
}

// One element: the clamp, Horner's rule on P and Q, the division and the clamp to [-1, 1].
template <const auto& Cf>
inline double tanh_one(double v, double clamp) {
  constexpr int K = static_cast<int>(Cf.num.size());
  v = v > clamp ? clamp : v;
  v = v < -clamp ? -clamp : v;
  const double s = v * v;
  double p = Cf.num[K - 1], q = Cf.den[K - 1];
  horner<Cf>(s, p, q, std::make_integer_sequence<int, K - 1>{});
  double r = v * p / q;
  // the rounding of P/Q can overshoot 1 by an ulp next to the clamp
  r = r > 1.0 ? 1.0 : r;
  r = r < -1.0 ? -1.0 : r;
  return r;
}

// Horner's rule is a chain of dependent multiplies and adds (13 steps, without FMA contraction:
// -ffp-contract=off keeps every ISA's bits the same). tanh_block evaluates 4 independent vectors
// of kLanes elements (GCC vector extensions: 8 lanes where the build targets AVX-512, one zmm
// register each, else 4, split into SSE pairs without AVX), step by step over all four, so four
// chains are in flight; every element still goes through the operations of tanh_one in the same
// order (the same bits whatever the width). The FP pipes and the divider, not the latency, bound
// it: the four chains measured about 10 % faster than one vector, and 8 lanes on AVX-512 twice
// as fast as 4 (docs/PERFORMANCE.md).
#if defined(__AVX512F__)
inline constexpr std::size_t kLanes = 8;
#else
inline constexpr std::size_t kLanes = 4;
#endif
using VD = double __attribute__((vector_size(kLanes * sizeof(double))));
inline constexpr std::size_t kBlock = 4 * kLanes;

template <const auto& Cf, int... I>
inline void horner4(const VD& s0, const VD& s1, const VD& s2, const VD& s3, VD& p0, VD& p1, VD& p2, VD& p3,
                    VD& q0, VD& q1, VD& q2, VD& q3, std::integer_sequence<int, I...>) {
  constexpr int K = static_cast<int>(Cf.num.size());
  ((p0 = p0 * s0 + Cf.num[K - 2 - I], p1 = p1 * s1 + Cf.num[K - 2 - I], p2 = p2 * s2 + Cf.num[K - 2 - I],
    p3 = p3 * s3 + Cf.num[K - 2 - I], q0 = q0 * s0 + Cf.den[K - 2 - I], q1 = q1 * s1 + Cf.den[K - 2 - I],
    q2 = q2 * s2 + Cf.den[K - 2 - I], q3 = q3 * s3 + Cf.den[K - 2 - I]),
   ...);
}

inline VD loadv(const double* x) {
  VD v;
  std::memcpy(&v, x, sizeof(VD));
  return v;
}

inline VD clampv(VD v, const VD& lo, const VD& hi) {
  v = v > hi ? hi : v;
  return v < lo ? lo : v;
}

template <const auto& Cf>
inline void tanh_block(const double* __restrict x, double* __restrict y, double clamp) {
  constexpr int K = static_cast<int>(Cf.num.size());
  constexpr std::size_t L = kLanes;
  const VD hi = VD{} + clamp, lo = -hi, one = VD{} + 1.0, m_one = -one;
  const VD v0 = clampv(loadv(x), lo, hi), v1 = clampv(loadv(x + L), lo, hi);
  const VD v2 = clampv(loadv(x + 2 * L), lo, hi), v3 = clampv(loadv(x + 3 * L), lo, hi);
  const VD s0 = v0 * v0, s1 = v1 * v1, s2 = v2 * v2, s3 = v3 * v3;
  VD p0 = VD{} + Cf.num[K - 1], p1 = p0, p2 = p0, p3 = p0;
  VD q0 = VD{} + Cf.den[K - 1], q1 = q0, q2 = q0, q3 = q0;
  horner4<Cf>(s0, s1, s2, s3, p0, p1, p2, p3, q0, q1, q2, q3, std::make_integer_sequence<int, K - 1>{});
  const VD r0 = clampv(v0 * p0 / q0, m_one, one), r1 = clampv(v1 * p1 / q1, m_one, one);
  const VD r2 = clampv(v2 * p2 / q2, m_one, one), r3 = clampv(v3 * p3 / q3, m_one, one);
  std::memcpy(y, &r0, sizeof(VD));
  std::memcpy(y + L, &r1, sizeof(VD));
  std::memcpy(y + 2 * L, &r2, sizeof(VD));
  std::memcpy(y + 3 * L, &r3, sizeof(VD));
}

// T: input/output type (double; float uses Eigen's kernel below). Cf is a TanhCf constant.
template <class T, const auto& Cf>
inline void tanh_kernel(const T* __restrict x, T* __restrict y, std::size_t n, double clamp) {
  std::size_t i = 0;
  if constexpr (std::is_same_v<T, double>)
    for (; i + kBlock <= n; i += kBlock) tanh_block<Cf>(x + i, y + i, clamp);
  for (; i < n; ++i) y[i] = static_cast<T>(tanh_one<Cf>(static_cast<double>(x[i]), clamp));
}

// in place (x == y) goes through this copy-free path; __restrict above is for distinct arrays
template <class T, const auto& Cf>
inline void tanh_any(const T* x, T* y, std::size_t n, double clamp) {
  if (x == y) {
    // chunked through a small stack buffer so that the kernel sees distinct arrays
    constexpr std::size_t kChunk = 256;
    T buf[kChunk];
    for (std::size_t i = 0; i < n; i += kChunk) {
      const std::size_t m = std::min(kChunk, n - i);
      std::memcpy(buf, x + i, m * sizeof(T));
      tanh_kernel<T, Cf>(buf, y + i, m, clamp);
    }
  } else {
    tanh_kernel<T, Cf>(x, y, n, clamp);
  }
}

constexpr std::uint64_t kGamma = 0x9E3779B97F4A7C15ull;

inline std::uint64_t splitmix(std::uint64_t z) {
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

// natural log of u in (0, 1], ~1e-14 relative: u = m 2^e with m in [sqrt(1/2), sqrt(2)),
// ln m = 2 atanh(r), r = (m-1)/(m+1), |r| <= 0.172, odd series to r^15
inline double log_unit(double u) {
  std::uint64_t bits = std::bit_cast<std::uint64_t>(u);
  std::int64_t e = static_cast<std::int64_t>(bits >> 52) - 1023;
  double m = std::bit_cast<double>((bits & 0x000FFFFFFFFFFFFFull) | 0x3FF0000000000000ull);
  const bool big = m > 1.4142135623730951;
  m = big ? 0.5 * m : m;
  e = big ? e + 1 : e;
  const double r = (m - 1.0) / (m + 1.0);
  const double r2 = r * r;
  double s = 1.0 / 15.0;
  s = s * r2 + 1.0 / 13.0;
  s = s * r2 + 1.0 / 11.0;
  s = s * r2 + 1.0 / 9.0;
  s = s * r2 + 1.0 / 7.0;
  s = s * r2 + 1.0 / 5.0;
  s = s * r2 + 1.0 / 3.0;
  s = s * r2 + 1.0;
  return static_cast<double>(static_cast<std::int32_t>(e)) * 0.6931471805599453 + 2.0 * r * s;
}

// Integer to double conversions AVX2 has instructions for: only signed 32-bit ones (unsigned and
// 64-bit ones are AVX-512), and one conversion the vectoriser cannot map keeps the whole draw loop
// scalar. Every value converted fits (an exponent, a 30-bit fraction), or goes through this
// exact shift: x - 2^31 as int32, plus 2^31.
inline double u32_to_double(std::uint32_t x) {
  return static_cast<double>(static_cast<std::int32_t>(x ^ 0x80000000u)) + 2147483648.0;
}

// the normal pair of one 64-bit word
inline void box_muller(std::uint64_t w, double& z0, double& z1) {
  const double u1 = (u32_to_double(static_cast<std::uint32_t>(w >> 32)) + 0.5) * 0x1.0p-32;
  const std::uint32_t lo = static_cast<std::uint32_t>(w);
  const double radius = __builtin_sqrt(-2.0 * log_unit(u1));
  // angle = (quadrant + f) pi/2 = quadrant pi/2 + pi/4 + h, h in (-pi/4, pi/4)
  const std::uint32_t quadrant = lo >> 30;
  const double f = (static_cast<double>(static_cast<std::int32_t>(lo & 0x3FFFFFFFu)) + 0.5) * 0x1.0p-30;
  const double h = (f - 0.5) * 1.5707963267948966;
  const double h2 = h * h;
  // Taylor series of sin and cos on |h| <= pi/4 (error < 1e-16)
  double sn = -1.0 / 1307674368000.0;
  sn = sn * h2 + 1.0 / 6227020800.0;
  sn = sn * h2 - 1.0 / 39916800.0;
  sn = sn * h2 + 1.0 / 362880.0;
  sn = sn * h2 - 1.0 / 5040.0;
  sn = sn * h2 + 1.0 / 120.0;
  sn = sn * h2 - 1.0 / 6.0;
  sn = sn * h2 + 1.0;
  sn = sn * h;
  double cs = 1.0 / 20922789888000.0;
  cs = cs * h2 - 1.0 / 87178291200.0;
  cs = cs * h2 + 1.0 / 479001600.0;
  cs = cs * h2 - 1.0 / 3628800.0;
  cs = cs * h2 + 1.0 / 40320.0;
  cs = cs * h2 - 1.0 / 720.0;
  cs = cs * h2 + 1.0 / 24.0;
  cs = cs * h2 - 1.0 / 2.0;
  cs = cs * h2 + 1.0;
  // rotate by pi/4, then by the quadrant
  const double c0 = (cs - sn) * 0.7071067811865476;
  const double s0 = (cs + sn) * 0.7071067811865476;
  const bool swap = (quadrant & 1u) != 0;
  double c = swap ? s0 : c0;
  double s = swap ? c0 : s0;
  c = (quadrant == 1u || quadrant == 2u) ? -c : c;
  s = (quadrant >= 2u) ? -s : s;
  z0 = radius * c;
  z1 = radius * s;
}

// pairs in chunks: the radius/angle loop writes two plain arrays (vectorisable), then the
// values are interleaved
template <class T>
void normal_impl(std::uint64_t key, T* out, std::size_t n) {
  constexpr std::size_t kChunk = 128;
  double z0[kChunk], z1[kChunk];
  const std::size_t pairs = (n + 1) / 2;
  for (std::size_t p0 = 0; p0 < pairs; p0 += kChunk) {
    const std::size_t m = std::min(kChunk, pairs - p0);
    for (std::size_t i = 0; i < m; ++i) box_muller(splitmix(key + (p0 + i + 1) * kGamma), z0[i], z1[i]);
    for (std::size_t i = 0; i < m; ++i) {
      const std::size_t j = 2 * (p0 + i);
      out[j] = static_cast<T>(z0[i]);
      if (j + 1 < n) out[j + 1] = static_cast<T>(z1[i]);
    }
  }
}
}  // namespace

void tanh(const float* x, float* y, std::size_t n) {
  // Eigen's vectorised float tanh, always on whole packets (the tail goes through a padded
  // packet), so that every element takes the same instructions wherever it sits in the array
  using Eigen::internal::ploadu;
  using Eigen::internal::pstoreu;
  using P = Eigen::internal::packet_traits<float>::type;
  constexpr std::size_t kW = sizeof(P) / sizeof(float);  // (unpacket_traits<P> drops P's vector attribute: a GCC warning)
  std::size_t i = 0;
  for (; i + kW <= n; i += kW) pstoreu(y + i, Eigen::internal::ptanh(ploadu<P>(x + i)));
  if (i < n) {
    alignas(64) float buf[kW] = {};
    std::memcpy(buf, x + i, (n - i) * sizeof(float));
    pstoreu(buf, Eigen::internal::ptanh(ploadu<P>(buf)));
    std::memcpy(y + i, buf, (n - i) * sizeof(float));
  }
}

void tanh(const double* x, double* y, std::size_t n) { tanh_any<double, kCfD>(x, y, n, 19.5); }

void normal(std::uint64_t key, double* out, std::size_t n) { normal_impl(key, out, n); }
void normal(std::uint64_t key, float* out, std::size_t n) { normal_impl(key, out, n); }

}  // namespace rcnav::vmath
