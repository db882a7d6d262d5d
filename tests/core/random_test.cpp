#include "core/random.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

namespace noctua {
namespace {

TEST(RandomTest, SameSeedSameStream) {
  Rng a(42, "shot");
  Rng b(42, "shot");
  for (int i = 0; i < 1000; ++i) ASSERT_EQ(a.NextU64(), b.NextU64());
}

TEST(RandomTest, StreamsDiffer) {
  EXPECT_NE(DeriveSeed(42, "shot"), DeriveSeed(42, "leak"));
  EXPECT_NE(DeriveSeed(42, "shot"), DeriveSeed(43, "shot"));
}

// mt19937_64's 10000th output for the default seed is fixed by the C++ standard
// ([rand.predef]); checking it proves the engine is the standard one, so streams are portable.
TEST(RandomTest, EngineIsTheStandardMt19937_64) {
  Rng rng(5489u);
  uint64_t v = 0;
  for (int i = 0; i < 10000; ++i) v = rng.NextU64();
  EXPECT_EQ(v, 9981545732273789042ull);
}

// The reference SplitMix64 (Vigna's splitmix64.c) seeded with 1234567 starts with these outputs.
TEST(RandomTest, SplitMix64IsTheReferenceSequence) {
  SplitMix64 rng(1234567u);
  EXPECT_EQ(rng.NextU64(), 6457827717110365317ull);
  EXPECT_EQ(rng.NextU64(), 3203168211198807973ull);
  EXPECT_EQ(rng.NextU64(), 9817491932198370423ull);
}

TEST(RandomTest, SplitMix64BelowIsUniformAndInRange) {
  SplitMix64 rng(7, "below");
  std::vector<int> counts(7, 0);
  const int n = 70000;
  for (int i = 0; i < n; ++i) {
    const uint64_t k = rng.Below(7);
    ASSERT_LT(k, 7u);
    ++counts[k];
  }
  // Each count is binomial(70000, 1/7): mean 10000, sd 92.6; 5 sd either side.
  for (const int c : counts) EXPECT_NEAR(c, 10000, 463);
  // The same seed and stream repeat the draws; another stream does not.
  SplitMix64 first(7, "below");
  SplitMix64 again(7, "below");
  SplitMix64 other(7, "other");
  const uint64_t x = first.NextU64();
  EXPECT_EQ(again.NextU64(), x);
  EXPECT_NE(other.NextU64(), x);
}

TEST(RandomTest, UniformMoments) {
  Rng rng(1, "u");
  double sum = 0;
  double sum2 = 0;
  const int n = 200000;
  for (int i = 0; i < n; ++i) {
    const double u = rng.Uniform();
    ASSERT_GE(u, 0.0);
    ASSERT_LT(u, 1.0);
    sum += u;
    sum2 += u * u;
  }
  EXPECT_NEAR(sum / n, 0.5, 0.005);
  EXPECT_NEAR(sum2 / n - 0.25, 1.0 / 12.0, 0.002);
}

TEST(RandomTest, NormalMoments) {
  Rng rng(2, "n");
  double sum = 0;
  double sum2 = 0;
  const int n = 200000;
  for (int i = 0; i < n; ++i) {
    const double x = rng.Normal(3.0, 2.0);
    sum += x;
    sum2 += x * x;
  }
  const double mean = sum / n;
  EXPECT_NEAR(mean, 3.0, 0.02);
  EXPECT_NEAR(std::sqrt(sum2 / n - mean * mean), 2.0, 0.02);
}

TEST(RandomTest, ExponentialAndPoissonMeans) {
  Rng rng(3, "e");
  double sum = 0;
  uint64_t count = 0;
  const int n = 100000;
  for (int i = 0; i < n; ++i) {
    sum += rng.Exponential(4.0);
    count += rng.Poisson(2.5);
  }
  EXPECT_NEAR(sum / n, 0.25, 0.004);
  EXPECT_NEAR(static_cast<double>(count) / n, 2.5, 0.03);
  EXPECT_NEAR(static_cast<double>(rng.Poisson(1000.0)), 1000.0, 200.0);
}

TEST(RandomTest, BelowIsUnbiasedAndInRange) {
  Rng rng(4, "b");
  std::vector<int> hist(7, 0);
  for (int i = 0; i < 70000; ++i) {
    const uint64_t v = rng.Below(7);
    ASSERT_LT(v, 7u);
    ++hist[v];
  }
  for (int h : hist) EXPECT_NEAR(h, 10000, 400);
}

// The ziggurat's deviates against the normal distribution: 4 million of them in 32 bins of 0.25
// from -4 to 4 (and the two tails beyond), each bin's count within 5 standard errors of
// N (Phi(b) - Phi(a)), Phi from erfc; and the mean and variance within 5 standard errors. From
// both generators the project draws them from.
template <class Generator>
void ExpectNormal(Generator rng) {
  constexpr int kN = 4'000'000;
  constexpr int kBins = 34;  // [-inf, -4), 32 bins of 0.25, [4, inf)
  std::vector<double> count(kBins, 0.0);
  double sum = 0.0;
  double sum2 = 0.0;
  for (int k = 0; k < kN; ++k) {
    const double z = ZigguratNormal(rng);
    sum += z;
    sum2 += z * z;
    const int bin = z < -4.0 ? 0 : z >= 4.0 ? kBins - 1 : 1 + static_cast<int>((z + 4.0) / 0.25);
    count[static_cast<std::size_t>(bin)] += 1.0;
  }
  const auto phi = [](double x) { return 0.5 * std::erfc(-x / std::sqrt(2.0)); };
  for (int b = 0; b < kBins; ++b) {
    const double lo = b == 0 ? -INFINITY : -4.0 + 0.25 * (b - 1);
    const double hi = b == kBins - 1 ? INFINITY : -4.0 + 0.25 * b;
    const double p = (std::isinf(hi) ? 1.0 : phi(hi)) - (std::isinf(lo) ? 0.0 : phi(lo));
    const double expected = kN * p;
    EXPECT_NEAR(count[static_cast<std::size_t>(b)], expected, 5.0 * std::sqrt(expected) + 1.0)
        << "bin " << b << " [" << lo << ", " << hi << ")";
  }
  EXPECT_NEAR(sum / kN, 0.0, 5.0 / std::sqrt(kN));
  EXPECT_NEAR(sum2 / kN, 1.0, 5.0 * std::sqrt(2.0 / kN));
}

// The ziggurat written as one loop (a strip, its rectangle, then the tail or the wedge, again
// from a new draw when rejected), on a table built as Ziggurat builds its own: the reference the
// out-of-line slow path must agree with, deviate for deviate.
class OneLoopZiggurat {
 public:
  OneLoopZiggurat() {
    const double f_r = std::exp(-0.5 * kR * kR);
    x_[0] = kArea / f_r;
    x_[1] = kR;
    f_[1] = f_r;
    for (std::size_t i = 1; i + 1 < kLayers; ++i) {
      f_[i + 1] = f_[i] + kArea / x_[i];
      x_[i + 1] = f_[i + 1] < 1.0 ? std::sqrt(-2.0 * std::log(f_[i + 1])) : 0.0;
    }
    f_[kLayers] = 1.0;
  }

  template <class Generator>
  double operator()(Generator& rng, int& slow) const {
    while (true) {
      const uint64_t bits = rng.NextU64();
      const auto i = static_cast<std::size_t>(bits & (kLayers - 1));
      const double sign = (bits & kLayers) != 0 ? -1.0 : 1.0;
      const double x = static_cast<double>(bits >> 11) * 0x1.0p-53 * x_[i];
      if (x < x_[i + 1]) return sign * x;
      ++slow;
      if (i == 0) {
        while (true) {
          const double a = -std::log(1.0 - rng.Uniform()) / kR;
          const double b = -std::log(1.0 - rng.Uniform());
          if (2.0 * b > a * a) return sign * (kR + a);
        }
      }
      const double y = f_[i] + rng.Uniform() * (f_[i + 1] - f_[i]);
      if (y < std::exp(-0.5 * x * x)) return sign * x;
    }
  }

 private:
  static constexpr std::size_t kLayers = 128;
  static constexpr double kR = 3.442619855899;
  static constexpr double kArea = 9.91256303526217e-3;
  double x_[kLayers + 1] = {};
  double f_[kLayers + 1] = {};
};

template <class Generator>
void ExpectSameDeviates(Generator a, Generator b) {
  const OneLoopZiggurat reference;
  int slow = 0;
  for (int k = 0; k < 1'000'000; ++k) {
    const double expected = reference(b, slow);
    ASSERT_EQ(ZigguratNormal(a), expected) << "deviate " << k;
  }
  // About 1 % of the draws leave the rectangles: the wedges and the tail were taken.
  EXPECT_GT(slow, 5'000);
}

TEST(RandomTest, ZigguratGivesTheOneLoopReferencesDeviates) {
  ExpectSameDeviates(Rng(7, "z"), Rng(7, "z"));
  ExpectSameDeviates(SplitMix64(7, "z"), SplitMix64(7, "z"));
}

TEST(RandomTest, ZigguratNormalHasTheNormalDistribution) {
  ExpectNormal(Rng(4, "ziggurat"));
  ExpectNormal(SplitMix64(4, "ziggurat"));
}

}  // namespace
}  // namespace noctua
