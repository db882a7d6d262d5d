#include "tools/eval/realism_eval.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>
#include <vector>

#include "core/check.hpp"
#include "core/random.hpp"
#include "sim/davis_noise.hpp"
#include "sim/event_emulator.hpp"

namespace noctua::eval {
namespace {

constexpr double kUsPerS = 1e6;

// A homogeneous Poisson process of rate_hz at every pixel where rate_of(p) says, over
// [0, duration_s), sorted by time (stable, so ties keep pixel order); every event ON.
template <typename RateOf>
std::vector<Event> PoissonStream(Resolution res, double duration_s, uint64_t seed,
                                 RateOf&& rate_of) {
  std::vector<Event> events;
  Rng rng(seed, "poisson");
  for (int y = 0; y < res.height; ++y) {
    for (int x = 0; x < res.width; ++x) {
      const double rate = rate_of(x, y);
      if (rate <= 0.0) continue;
      for (double t = rng.Exponential(rate); t < duration_s; t += rng.Exponential(rate)) {
        events.push_back({static_cast<int64_t>(t * kUsPerS), static_cast<uint16_t>(x),
                          static_cast<uint16_t>(y), true});
      }
    }
  }
  std::stable_sort(events.begin(), events.end(),
                   [](const Event& a, const Event& b) { return a.t < b.t; });
  return events;
}

// The complementary CDF at the histogram edge closest to t_s.
double CcdfAt(const LogHistogram& h, double t_s) {
  const std::vector<double> ccdf = h.Ccdf();
  std::size_t best = 0;
  for (std::size_t i = 0; i < h.edges.size(); ++i) {
    if (std::fabs(std::log(h.edges[i] / t_s)) < std::fabs(std::log(h.edges[best] / t_s))) best = i;
  }
  EXPECT_NEAR(h.edges[best], t_s, 1e-9 * t_s) << "no edge at " << t_s;
  return ccdf[best];
}

TEST(LogHistogramTest, EdgesBinsAndTails) {
  LogHistogram h = LogHistogram::Make(0.01, 1000.0, 5);
  ASSERT_EQ(h.counts.size(), 25u);  // 5 decades x 5 bins
  EXPECT_NEAR(h.edges[5], 0.1, 1e-12);
  EXPECT_NEAR(h.edges.back(), 1000.0, 1e-9);
  h.Add(0.0);      // below
  h.Add(0.00999);  // below
  h.Add(0.1);      // first value of bin 5
  h.Add(0.0999);   // last bin below 0.1
  h.Add(1000.0);   // above
  EXPECT_EQ(h.below, 2u);
  EXPECT_EQ(h.above, 1u);
  EXPECT_EQ(h.counts[5], 1u);
  EXPECT_EQ(h.counts[4], 1u);
  EXPECT_EQ(h.total(), 5u);
  const auto ccdf = h.Ccdf();
  EXPECT_DOUBLE_EQ(ccdf[0], 3.0 / 5.0);  // values >= 0.01
  EXPECT_DOUBLE_EQ(ccdf[5], 2.0 / 5.0);  // 0.1 and 1000
  EXPECT_DOUBLE_EQ(ccdf.back(), 1.0 / 5.0);
  EXPECT_THROW(LogHistogram::Make(0.0, 1.0, 5), Error);
  EXPECT_THROW(LogHistogram::Make(1.0, 1.0, 5), Error);
}

TEST(NoiseStatsTest, PoissonStreamGivesItsRateAndExponentialIntervals) {
  const Resolution res{50, 40};
  const double rate = 20.0;
  const double duration = 10.0;
  std::vector<Event> events = PoissonStream(res, duration, 7, [&](int, int) { return rate; });
  // A known mix: every third event (by time order) OFF, so ON:OFF is 2 up to rounding.
  for (std::size_t i = 0; i < events.size(); ++i) events[i].on = i % 3 != 0;
  const uint64_t n = events.size();
  const NoiseStats s =
      ComputeNoiseStats(events, res, {}, 0, static_cast<int64_t>(duration * kUsPerS));
  EXPECT_EQ(s.pixels, 2000u);
  EXPECT_EQ(s.events, n);
  EXPECT_EQ(s.off_events, (n + 2) / 3);
  EXPECT_EQ(s.on_events, n - (n + 2) / 3);
  EXPECT_NEAR(s.on_off_ratio, 2.0, 1e-4);
  EXPECT_NEAR(s.mean_rate_hz, rate, 0.02 * rate);
  // 200 expected events per pixel: the median count is within a few % of it.
  EXPECT_NEAR(s.median_rate_hz, rate, 0.05 * rate);
  EXPECT_EQ(s.silent_fraction, 0.0);
  EXPECT_EQ(s.hot_pixels, 0u);
  // Intervals of a Poisson process: P(T >= t) = exp(-r t); median ln 2 / r.
  EXPECT_EQ(s.intervals, n - 2000);
  for (const double t : {1e-2, std::pow(10.0, -1.4), 1e-1}) {
    EXPECT_NEAR(CcdfAt(s.iei_hist, t), std::exp(-rate * t), 0.01) << "t = " << t;
  }
  EXPECT_NEAR(s.iei_median_s, std::numbers::ln2 / rate, 0.03 * std::numbers::ln2 / rate);
  // Counts of mean 200 (sigma 14) put nearly every pixel in the bin [15.8, 25.1) Hz.
  const std::vector<double> frac = s.rate_hist.Fractions();
  std::size_t bin = 0;
  while (!(s.rate_hist.edges[bin] <= rate && rate < s.rate_hist.edges[bin + 1])) ++bin;
  EXPECT_GT(frac[bin], 0.98);
}

TEST(NoiseStatsTest, HotSilentMaskAndWindow) {
  // 10x10 pixels: 90 at 10 Hz, 7 silent, 3 at 1000 Hz, each regular over 10 s.
  const Resolution res{10, 10};
  std::vector<Event> events;
  for (uint32_t p = 0; p < 100; ++p) {
    if (p >= 90 && p < 97) continue;
    const int64_t step_us = p < 90 ? 100'000 : 1'000;
    for (int64_t t = 0; t < 10'000'000; t += step_us) {
      events.push_back({t, static_cast<uint16_t>(p % 10), static_cast<uint16_t>(p / 10), true});
    }
  }
  std::stable_sort(events.begin(), events.end(),
                   [](const Event& a, const Event& b) { return a.t < b.t; });
  const NoiseStats all = ComputeNoiseStats(events, res, {}, 0, 10'000'000);
  EXPECT_EQ(all.pixels, 100u);
  EXPECT_DOUBLE_EQ(all.median_rate_hz, 10.0);
  EXPECT_DOUBLE_EQ(all.hot_threshold_hz, 200.0);
  EXPECT_EQ(all.hot_pixels, 3u);
  EXPECT_DOUBLE_EQ(all.silent_fraction, 0.07);
  EXPECT_DOUBLE_EQ(all.mean_rate_hz, (90.0 * 100 + 3.0 * 10'000) / (100.0 * 10.0));
  EXPECT_EQ(all.off_events, 0u);
  EXPECT_EQ(all.on_off_ratio, 0.0);  // no OFF events
  // 90 x 99 intervals of 100 ms against 3 x 9999 of 1 ms.
  EXPECT_EQ(all.intervals, 90u * 99u + 3u * 9999u);
  EXPECT_DOUBLE_EQ(all.iei_median_s, 1e-3);

  std::vector<uint8_t> mask(100, 0);
  std::fill(mask.begin(), mask.begin() + 90, uint8_t{1});
  const NoiseStats half = ComputeNoiseStats(events, res, mask, 0, 5'000'000);
  EXPECT_EQ(half.pixels, 90u);
  EXPECT_EQ(half.events, 90u * 50u);
  EXPECT_DOUBLE_EQ(half.mean_rate_hz, 10.0);
  EXPECT_EQ(half.hot_pixels, 0u);
  EXPECT_EQ(half.silent_fraction, 0.0);
  EXPECT_DOUBLE_EQ(half.iei_median_s, 0.1);
}

TEST(NoiseStatsTest, BadInputThrows) {
  const Resolution res{4, 4};
  const std::vector<Event> unsorted = {{10, 0, 0, true}, {5, 1, 0, true}};
  EXPECT_THROW(ComputeNoiseStats(unsorted, res, {}, 0, 100), Error);
  const std::vector<Event> off_sensor = {{10, 4, 0, true}};
  EXPECT_THROW(ComputeNoiseStats(off_sensor, res, {}, 0, 100), Error);
  const std::vector<uint8_t> short_mask(3, 1);
  EXPECT_THROW(ComputeNoiseStats({}, res, short_mask, 0, 100), Error);
  EXPECT_THROW(ComputeNoiseStats({}, res, {}, 100, 100), Error);
  NoiseStatsOptions bad;
  bad.hot_factor = 1.0;
  EXPECT_THROW(ComputeNoiseStats({}, res, {}, 0, 100, bad), Error);
}

TEST(QuietRegionTest, PicksTheQuietBlockNotTheBusyOne) {
  // 40x40 pixels in 16 blocks of 10x10 at 5 Hz; block (1, 1) busy at 200 Hz, block (2, 3)
  // quiet at 0.2 Hz.
  const Resolution res{40, 40};
  const auto events = PoissonStream(res, 10.0, 3, [](int x, int y) {
    if (x / 10 == 1 && y / 10 == 1) return 200.0;
    if (x / 10 == 2 && y / 10 == 3) return 0.2;
    return 5.0;
  });
  const uint32_t quiet = 3 * 4 + 2;
  const uint32_t busy = 1 * 4 + 1;
  QuietRegionOptions options;
  options.fraction = 1.0 / 16.0;
  const QuietRegion one = SelectQuietRegion(events, res, options);
  EXPECT_EQ(one.blocks_x, 4);
  EXPECT_EQ(one.blocks_y, 4);
  ASSERT_EQ(one.blocks, std::vector<uint32_t>{quiet});
  EXPECT_EQ(std::count(one.mask.begin(), one.mask.end(), 1), 100);
  for (int y = 0; y < 40; ++y) {
    for (int x = 0; x < 40; ++x) {
      const bool inside = x / 10 == 2 && y / 10 == 3;
      EXPECT_EQ(one.mask[static_cast<std::size_t>(y * 40 + x)], inside ? 1 : 0);
    }
  }
  // Every block but one: the busy block is the one left out.
  options.fraction = 15.0 / 16.0;
  const QuietRegion most = SelectQuietRegion(events, res, options);
  EXPECT_EQ(most.blocks.size(), 15u);
  EXPECT_EQ(std::find(most.blocks.begin(), most.blocks.end(), busy), most.blocks.end());
  EXPECT_NE(std::find(most.blocks.begin(), most.blocks.end(), quiet), most.blocks.end());

  // The quiet block's statistics give its rate.
  const NoiseStats s = ComputeNoiseStats(events, res, one.mask, 0, 10'000'000);
  EXPECT_EQ(s.pixels, 100u);
  EXPECT_NEAR(s.mean_rate_hz, 0.2, 0.2 * 0.25);  // 200 events expected: sigma 7 %

  options.block = 41;
  EXPECT_THROW(SelectQuietRegion(events, res, options), Error);
}

TEST(SimulatedDarkSceneTest, MeanRateIsTheModelsShotPlusLeak) {
  const Resolution res{60, 45};
  const double lux = 0.1;
  const double duration = 10.0;
  const SimulatedStream stream = SimulateStaticScene(sim::EventEmulator::Preset("davis240-night"),
                                                     res, lux, duration, 0.01, 5);
  ASSERT_EQ(stream.events.size(), stream.labels.size());
  // A static scene makes no signal events.
  for (const auto& label : stream.labels) ASSERT_NE(label.source, sim::EventSource::kSignal);
  // Hot pixels aside, every pixel fires at the model's shot plus leak rate (the log-normal spread
  // keeps the mean over pixels); the refractory period removes a fraction ~ rate * 0.5 ms.
  const sim::DavisNoise::Params noise = sim::EventEmulator::Params{}.noise;
  ASSERT_EQ(stream.hot_pixels.size(), static_cast<std::size_t>(noise.hot_pixels));
  std::vector<uint8_t> mask(res.pixels(), 1);
  for (const uint32_t p : stream.hot_pixels) mask[p] = 0;
  const NoiseStats s =
      ComputeNoiseStats(stream.events, res, mask, 0, static_cast<int64_t>(duration * kUsPerS));
  const double model = stream.shot_rate_hz + stream.leak_rate_hz;
  // The configured formulas, by hand: 5 Hz * 1 / (0.1 + 1) and 0.1 Hz * (1 + 0.1 / 100).
  EXPECT_NEAR(stream.shot_rate_hz, 5.0 / 1.1, 1e-12);
  EXPECT_NEAR(stream.leak_rate_hz, 0.1 * 1.001, 1e-12);
  EXPECT_NEAR(s.mean_rate_hz, model, 0.05 * model);
  // Shot events are ON with probability 1.35 / 2.35, leak events always.
  const double p_on = noise.shot_on_off_ratio / (1.0 + noise.shot_on_off_ratio);
  const double on_off =
      (stream.shot_rate_hz * p_on + stream.leak_rate_hz) / (stream.shot_rate_hz * (1.0 - p_on));
  EXPECT_NEAR(s.on_off_ratio, on_off, 0.03 * on_off);
  EXPECT_EQ(s.silent_fraction, 0.0);

  // Without noise sources the same scene is silent.
  const SimulatedStream clean =
      SimulateStaticScene(sim::EventEmulator::Preset("davis240-clean"), res, lux, 2.0, 0.01, 5);
  EXPECT_TRUE(clean.events.empty());
  EXPECT_EQ(clean.shot_rate_hz + clean.leak_rate_hz, 0.0);

  EXPECT_THROW(SimulateStaticScene({}, res, -1.0, 1.0, 0.01, 1), Error);
  EXPECT_THROW(SimulateStaticScene({}, res, 1.0, 1.0, 2.0, 1), Error);
}

// The contrast illuminance is simulated (with its quiet blocks) even when --lux leaves it out;
// the levels come dark to bright whatever their order on the command line.
TEST(RunRealismTest, ContrastLevelAlwaysSimulatedAndLevelsSorted) {
  RealismOptions options;
  options.recordings = {};
  options.lux = {10.0, 0.1};
  options.sim_duration_s = 0.2;
  const RealismReport report = RunRealism(options);
  std::vector<std::string> night_all;
  std::vector<std::string> quiet;
  int clean = 0;
  for (const RealismRow& r : report.rows) {
    if (r.kind != "simulated") continue;
    if (r.source.starts_with("davis240-clean")) ++clean;
    if (!r.source.starts_with("davis240-night")) continue;
    (r.region.starts_with("all") ? night_all : quiet).push_back(r.source);
  }
  EXPECT_EQ(night_all, (std::vector<std::string>{"davis240-night, 0.1 lux", "davis240-night, 1 lux",
                                                 "davis240-night, 10 lux"}));
  EXPECT_EQ(quiet, std::vector<std::string>{"davis240-night, 1 lux"});
  EXPECT_EQ(clean, 1);
}

}  // namespace
}  // namespace noctua::eval
