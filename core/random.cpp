#include "core/random.hpp"

#include <cmath>

namespace noctua {

uint64_t Rng::Below(uint64_t n) {
  return UniformBelow([this] { return engine_(); }, n);
}

double Rng::Normal() {
  if (has_spare_) {
    has_spare_ = false;
    return spare_;
  }
  double u = 0.0;
  double v = 0.0;
  double s = 0.0;
  do {
    u = 2.0 * Uniform() - 1.0;
    v = 2.0 * Uniform() - 1.0;
    s = u * u + v * v;
  } while (s >= 1.0 || s == 0.0);
  const double f = std::sqrt(-2.0 * std::log(s) / s);
  spare_ = v * f;
  has_spare_ = true;
  return u * f;
}

double Rng::Exponential(double rate) {
  // 1 - Uniform() lies in (0, 1], so the log is finite.
  return -std::log(1.0 - Uniform()) / rate;
}

uint64_t Rng::Poisson(double mean) {
  if (mean <= 0.0) return 0;
  if (mean > 64.0) {
    const double x = std::round(Normal(mean, std::sqrt(mean)));
    return x < 0.0 ? 0 : static_cast<uint64_t>(x);
  }
  return KnuthPoisson(*this, mean);
}

const Ziggurat& Ziggurat::Get() {
  static const Ziggurat table;
  return table;
}

Ziggurat::Ziggurat() {
  const double f_r = std::exp(-0.5 * kR * kR);
  x_[0] = kArea / f_r;
  f_[0] = 0.0;
  x_[1] = kR;
  f_[1] = f_r;
  for (std::size_t i = 1; i + 1 < kLayers; ++i) {
    const double f_next = f_[i] + kArea / x_[i];
    f_[i + 1] = f_next;
    x_[i + 1] = f_next < 1.0 ? std::sqrt(-2.0 * std::log(f_next)) : 0.0;
  }
  x_[kLayers] = 0.0;
  f_[kLayers] = 1.0;
}

}  // namespace noctua
