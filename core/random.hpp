#pragma once
/// Seeded random numbers that give the same sequence on every standard library.
///
/// Each random component owns a generator (Rng, or SplitMix64 where a draw must be cheap) seeded
/// from the run seed and a stable stream name, so adding a new component never shifts the numbers
/// of the others. The distributions are the project's own
/// code: the std distributions differ between standard libraries.

#include <cmath>
#include <cstdint>
#include <random>
#include <string_view>

namespace noctua {

/// SplitMix64 finaliser: a well-mixed 64-bit hash of x.
[[nodiscard]] constexpr uint64_t Mix64(uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

/// Sub-seed for the stream called name under the run seed (FNV-1a of the name, then mixed).
[[nodiscard]] constexpr uint64_t DeriveSeed(uint64_t seed, std::string_view name) {
  uint64_t h = 0xCBF29CE484222325ull;
  for (char c : name) {
    h ^= static_cast<unsigned char>(c);
    h *= 0x100000001B3ull;
  }
  return Mix64(seed ^ Mix64(h));
}

/// Uniform integer in [0, n), n > 0, from a source of uniform 64-bit words, without modulo bias
/// (Lemire, "Fast random integer generation in an interval", 2019).
template <class NextU64>
[[nodiscard]] uint64_t UniformBelow(NextU64&& next, uint64_t n) {
  uint64_t x = next();
  __uint128_t m = static_cast<__uint128_t>(x) * n;
  auto low = static_cast<uint64_t>(m);
  if (low < n) {
    const uint64_t threshold = (0 - n) % n;
    while (low < threshold) {
      x = next();
      m = static_cast<__uint128_t>(x) * n;
      low = static_cast<uint64_t>(m);
    }
  }
  return static_cast<uint64_t>(m >> 64);
}

/// The SplitMix64 sequence (Steele, Lea and Flood, "Fast splittable pseudorandom number
/// generators", 2014): a state of one word that steps by the golden-ratio constant, each output
/// its Mix64. Seeding costs nothing and a draw a few instructions: for code that starts a fresh
/// stream per unit of work in a hot loop (the Hough detector's slices) or draws per pixel and
/// frame (the frame camera's noise); Rng's engine for the rest.
class SplitMix64 {
 public:
  explicit SplitMix64(uint64_t seed) : state_(seed) {}
  SplitMix64(uint64_t seed, std::string_view stream) : state_(DeriveSeed(seed, stream)) {}

  uint64_t NextU64() {
    const uint64_t x = state_;
    state_ += 0x9E3779B97F4A7C15ull;
    return Mix64(x);
  }
  /// Uniform in [0, 1) with 53 random bits.
  double Uniform() { return static_cast<double>(NextU64() >> 11) * 0x1.0p-53; }
  /// Uniform integer in [0, n), n > 0, without modulo bias.
  uint64_t Below(uint64_t n) {
    return UniformBelow([this] { return NextU64(); }, n);
  }

 private:
  uint64_t state_;
};

/// A Poisson count of a small mean (> 0; used up to 64) by Knuth's product of uniforms, from any
/// generator with Uniform() (Rng, SplitMix64): the count of uniforms whose running product stays
/// above exp(-mean).
template <class Generator>
[[nodiscard]] uint64_t KnuthPoisson(Generator& rng, double mean) {
  const double limit = std::exp(-mean);
  uint64_t k = 0;
  double p = rng.Uniform();
  while (p > limit) {
    ++k;
    p *= rng.Uniform();
  }
  return k;
}

/// A std::mt19937_64 (whose output the standard fixes) with portable distributions.
class Rng {
 public:
  explicit Rng(uint64_t seed) : engine_(seed) {}
  Rng(uint64_t seed, std::string_view stream) : engine_(DeriveSeed(seed, stream)) {}

  uint64_t NextU64() { return engine_(); }
  /// Uniform in [0, 1) with 53 random bits.
  double Uniform() { return static_cast<double>(engine_() >> 11) * 0x1.0p-53; }
  /// Uniform in [lo, hi).
  double Uniform(double lo, double hi) { return lo + (hi - lo) * Uniform(); }
  /// Uniform integer in [0, n), n > 0, without modulo bias (Lemire's method).
  uint64_t Below(uint64_t n);
  /// Standard normal (Marsaglia's polar method; the spare value is kept).
  double Normal();
  double Normal(double mean, double sigma) { return mean + sigma * Normal(); }
  /// Exponential with the given rate (1/mean), rate > 0.
  double Exponential(double rate);
  /// Poisson count with the given mean (inversion for small means, normal approximation above 64).
  uint64_t Poisson(double mean);
  bool Bernoulli(double p) { return Uniform() < p; }

 private:
  std::mt19937_64 engine_;
  double spare_ = 0.0;
  bool has_spare_ = false;
};

/// A standard normal deviate by the ziggurat method (Marsaglia and Tsang, 2000) from one 64-bit
/// draw in about 99 % of the calls, against a logarithm and a square root per pair for the polar
/// method. Under f(x) = exp(-x^2 / 2) lie kLayers strips of equal area kArea: strip i is
/// [0, x[i]] x [f(x[i]), f(x[i + 1])], with x[1] = kR, x[i + 1] = f^-1(f(x[i]) + kArea / x[i]),
/// x[kLayers] = 0; the base strip 0 (below f(kR), with the tail beyond kR) has the width
/// x[0] = kArea / f(kR). A point x = U x[i] of a random strip is accepted at once when x <
/// x[i + 1]; otherwise it lies in the strip's wedge (tested against f) or, for the base strip, in
/// the tail (sampled by Marsaglia's exponential method).
class Ziggurat {
 public:
  /// The one table (built at the first call).
  static const Ziggurat& Get();

  /// A deviate from rng: any generator with NextU64() and Uniform() (Rng, SplitMix64).
  template <class Generator>
  double operator()(Generator& rng) const {
    const uint64_t bits = rng.NextU64();
    const auto i = static_cast<std::size_t>(bits & (kLayers - 1));
    const double x = static_cast<double>(bits >> 11) * 0x1.0p-53 * x_[i];
    if (x < x_[i + 1]) [[likely]] {
      return (bits & kLayers) != 0 ? -x : x;
    }
    return Beyond(rng, bits, x);
  }

 private:
  // The rest of a draw whose point x (from bits) fell outside its strip's rectangle, out of line
  // so that the common case above keeps its registers.
  template <class Generator>
  [[gnu::noinline]] double Beyond(Generator& rng, uint64_t bits, double x) const {
    while (true) {
      const auto i = static_cast<std::size_t>(bits & (kLayers - 1));
      const double sign = (bits & kLayers) != 0 ? -1.0 : 1.0;
      if (i == 0) {
        // The tail beyond kR: x = kR + a with a exponential of rate kR, accepted with
        // probability exp(-a^2 / 2).
        while (true) {
          const double a = -std::log(1.0 - rng.Uniform()) / kR;
          const double b = -std::log(1.0 - rng.Uniform());
          if (2.0 * b > a * a) return sign * (kR + a);
        }
      }
      // The wedge between the strip's rectangle and the curve.
      const double y = f_[i] + rng.Uniform() * (f_[i + 1] - f_[i]);
      if (y < std::exp(-0.5 * x * x)) return sign * x;
      // Rejected: a new point.
      bits = rng.NextU64();
      const auto j = static_cast<std::size_t>(bits & (kLayers - 1));
      x = static_cast<double>(bits >> 11) * 0x1.0p-53 * x_[j];
      if (x < x_[j + 1]) return (bits & kLayers) != 0 ? -x : x;
    }
  }

  static constexpr std::size_t kLayers = 128;
  // The start of the tail and the strips' area for 128 strips (the solution of x[128] = 0).
  static constexpr double kR = 3.442619855899;
  static constexpr double kArea = 9.91256303526217e-3;

  Ziggurat();

  double x_[kLayers + 1] = {};
  double f_[kLayers + 1] = {};
};

/// A standard normal deviate from rng by the ziggurat method: one 64-bit draw in about 99 % of the
/// calls. The emulator's threshold and latency jitter and the frames' noise use it.
template <class Generator>
[[nodiscard]] double ZigguratNormal(Generator& rng) {
  return Ziggurat::Get()(rng);
}

}  // namespace noctua
