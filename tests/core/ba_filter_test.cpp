#include "core/ba_filter.hpp"

#include <gtest/gtest.h>

#include <algorithm>

#include "core/check.hpp"
#include "core/random.hpp"
#include "core/synth/noise.hpp"
#include "tests/testing/alloc_counter.hpp"

namespace noctua {
namespace {

using Params = CorrelationFilter::Params;

// A direct reading of the definition: int64 times, bounds-checked neighbours, no padding.
class ReferenceFilter {
 public:
  ReferenceFilter(Resolution res, Params p)
      : res_(res), p_(p), last_(2, std::vector<int64_t>(res.pixels(), kNone)) {}
  bool Accept(const Event& e) {
    auto& last = last_[p_.polarity_aware && e.on ? 1 : 0];
    const int r = p_.window / 2;
    int count = 0;
    for (int dy = -r; dy <= r; ++dy) {
      for (int dx = -r; dx <= r; ++dx) {
        const int x = e.x + dx;
        const int y = e.y + dy;
        if ((dx == 0 && dy == 0) || x < 0 || y < 0 || x >= res_.width || y >= res_.height) continue;
        const int64_t t = last[static_cast<std::size_t>(y * res_.width + x)];
        if (t != kNone && e.t - t <= p_.dt_us) ++count;
      }
    }
    int64_t& own = last[static_cast<std::size_t>(e.y * res_.width + e.x)];
    const bool first = own == kNone;
    own = e.t;
    return count >= p_.k || (first && p_.first_event_passes);
  }

 private:
  static constexpr int64_t kNone = INT64_MIN;
  Resolution res_;
  Params p_;
  std::vector<std::vector<int64_t>> last_;
};

std::vector<Event> RandomClusteredEvents(uint64_t seed, std::size_t n, Resolution res,
                                         int64_t mean_gap_us) {
  Rng rng(seed, "filter-test");
  std::vector<Event> ev;
  int64_t t = 0;
  int cx = res.width / 2;
  int cy = res.height / 2;
  for (std::size_t i = 0; i < n; ++i) {
    t += static_cast<int64_t>(rng.Exponential(1.0 / static_cast<double>(mean_gap_us)));
    if (rng.Bernoulli(0.3)) {  // isolated noise anywhere
      ev.push_back({t, static_cast<uint16_t>(rng.Below(static_cast<uint64_t>(res.width))),
                    static_cast<uint16_t>(rng.Below(static_cast<uint64_t>(res.height))),
                    rng.Bernoulli(0.5)});
    } else {  // a wandering cluster, so that neighbours support each other
      cx = std::clamp(cx + static_cast<int>(rng.Below(3)) - 1, 0, res.width - 1);
      cy = std::clamp(cy + static_cast<int>(rng.Below(3)) - 1, 0, res.height - 1);
      const int x = std::clamp(cx + static_cast<int>(rng.Below(9)) - 4, 0, res.width - 1);
      const int y = std::clamp(cy + static_cast<int>(rng.Below(9)) - 4, 0, res.height - 1);
      ev.push_back({t, static_cast<uint16_t>(x), static_cast<uint16_t>(y), rng.Bernoulli(0.5)});
    }
  }
  return ev;
}

TEST(BaFilterTest, IsolatedEventIsRejectedSupportedEventPasses) {
  CorrelationFilter f(kDavis240, {9, 2, 1000, false, false});
  EXPECT_FALSE(f.Accept({0, 100, 100, true}));
  EXPECT_FALSE(f.Accept({10, 104, 100, true}));    // one neighbour (4 px away) within dt
  EXPECT_TRUE(f.Accept({20, 100, 104, false}));    // two neighbours
  EXPECT_FALSE(f.Accept({5000, 100, 100, true}));  // all support older than dt
}

TEST(BaFilterTest, OwnPixelDoesNotSupportItself) {
  CorrelationFilter f(kDavis240, {3, 1, 1000, false, false});
  for (int i = 0; i < 10; ++i) EXPECT_FALSE(f.Accept({i * 10, 50, 50, true}));
}

TEST(BaFilterTest, WindowSizeMatters) {
  CorrelationFilter knn(kDavis240, {9, 1, 1000, false, false});
  CorrelationFilter baf(kDavis240, CorrelationFilter::BafParams(1000));
  for (auto* f : {&knn, &baf}) f->Accept({0, 10, 10, true});
  EXPECT_TRUE(knn.Accept({5, 14, 14, true}));
  EXPECT_FALSE(baf.Accept({5, 14, 14, true}));
  EXPECT_TRUE(baf.Accept({6, 11, 11, true}));
}

TEST(BaFilterTest, DtBoundaryIsInclusive) {
  CorrelationFilter f(kDavis240, CorrelationFilter::BafParams(100));
  f.Accept({1000, 5, 5, true});
  EXPECT_TRUE(f.Accept({1100, 6, 5, true}));
  EXPECT_FALSE(f.Accept({1201, 7, 7, true}));  // (6,5) at 1100 is 101 us old
}

// The 9x9 window counts in vectors (v > threshold - 1): the boundary must hold there too, in
// every column of the window (the ninth is counted apart), with and without polarity.
TEST(BaFilterTest, DtBoundaryIsInclusiveInTheNineByNineWindow) {
  for (const bool polarity : {false, true}) {
    for (int dx = -4; dx <= 4; ++dx) {
      CorrelationFilter f(kDavis240, {9, 1, 100, polarity, false});
      const auto x = static_cast<uint16_t>(50 + dx);
      f.Accept({1000, x, 46, true});
      EXPECT_TRUE(f.Accept({1100, 50, 50, true})) << "dx " << dx << " exactly dt old";
      CorrelationFilter g(kDavis240, {9, 1, 100, polarity, false});
      g.Accept({1000, x, 46, true});
      EXPECT_FALSE(g.Accept({1101, 50, 50, true})) << "dx " << dx << " 1 us past dt";
    }
  }
}

TEST(BaFilterTest, OffSensorEventsAreRejectedAndLeaveTheSurface) {
  CorrelationFilter f(kDavis240, {9, 1, 1000, false, false});
  std::vector<Event> out;
  const std::vector<Event> in = {{0, 240, 10, true}, {1, 239, 180, true}, {2, 65535, 65535, false}};
  f.Process(in, out);
  EXPECT_TRUE(out.empty());
  EXPECT_EQ(f.counters().events_in, 3u);
  EXPECT_EQ(f.counters().events_out, 0u);
  // Had (240, 10) or (239, 180) been stored (in the padding), they would support these.
  EXPECT_FALSE(f.Accept({5, 239, 10, true}));
  EXPECT_FALSE(f.Accept({6, 239, 179, true}));
  EXPECT_TRUE(f.Accept({7, 239, 11, true}));  // supported by (239, 10), on the sensor
}

TEST(BaFilterTest, PolarityAwareCountsSamePolarityOnly) {
  CorrelationFilter f(kDavis240, {3, 1, 1000, true, false});
  f.Accept({0, 20, 20, true});
  EXPECT_FALSE(f.Accept({1, 21, 20, false}));
  EXPECT_TRUE(f.Accept({2, 21, 21, true}));
}

TEST(BaFilterTest, FirstEventOption) {
  CorrelationFilter f(kDavis240, {9, 2, 1000, false, true});
  EXPECT_TRUE(f.Accept({0, 3, 3, true}));
  EXPECT_FALSE(f.Accept({10, 3, 3, true}));
}

TEST(BaFilterTest, CornersOfTheSensorAreSafe) {
  CorrelationFilter f(kDavis240, {9, 1, 1000, false, false});
  EXPECT_FALSE(f.Accept({0, 0, 0, true}));
  EXPECT_TRUE(f.Accept({1, 4, 4, true}));
  EXPECT_FALSE(f.Accept({2, 239, 179, true}));
  EXPECT_TRUE(f.Accept({3, 235, 175, true}));
}

TEST(BaFilterTest, MatchesTheReferenceDefinition) {
  const std::vector<Params> configs = {{9, 2, 5000, false, false}, {9, 4, 20000, true, false},
                                       {3, 1, 3000, false, false}, {3, 2, 10000, false, true},
                                       {5, 3, 8000, false, false}, {15, 6, 30000, true, true}};
  const auto events = RandomClusteredEvents(7, 40000, kDavis240, 50);
  for (const Params& p : configs) {
    CorrelationFilter fast(kDavis240, p);
    ReferenceFilter ref(kDavis240, p);
    std::size_t kept = 0;
    for (std::size_t i = 0; i < events.size(); ++i) {
      const bool expected = ref.Accept(events[i]);
      ASSERT_EQ(fast.Accept(events[i]), expected) << fast.Name() << " event " << i;
      kept += expected ? 1 : 0;
    }
    EXPECT_GT(kept, events.size() / 10) << "the case must exercise both outcomes";
    EXPECT_LT(kept, events.size()) << "the case must exercise both outcomes";
  }
}

// Process and Classify run their own loops (branch-free output); they must decide as Accept does.
TEST(BaFilterTest, ProcessAndClassifyDecideAsTheReference) {
  const std::vector<Params> configs = {{9, 4, 5000, true, false},
                                       {9, 2, 5000, false, true},
                                       {3, 2, 10000, false, false},
                                       {7, 3, 8000, true, false}};
  const auto events = RandomClusteredEvents(13, 30000, kDavis240, 40);
  for (const Params& p : configs) {
    ReferenceFilter ref(kDavis240, p);
    std::vector<Event> expected_kept;
    std::vector<uint8_t> expected_keep;
    for (const Event& e : events) {
      const bool pass = ref.Accept(e);
      expected_keep.push_back(pass ? 1 : 0);
      if (pass) expected_kept.push_back(e);
    }
    CorrelationFilter processed(kDavis240, p);
    std::vector<Event> kept = {Event{-1, 0, 0, false}};  // what was there stays in front
    processed.Process(events, kept);
    ASSERT_EQ(kept.size(), expected_kept.size() + 1) << processed.Name();
    EXPECT_EQ(kept.front().t, -1);
    EXPECT_TRUE(std::equal(kept.begin() + 1, kept.end(), expected_kept.begin()))
        << processed.Name();
    EXPECT_EQ(processed.counters().events_out, expected_kept.size());
    CorrelationFilter classified(kDavis240, p);
    std::vector<uint8_t> keep;
    classified.Classify(events, keep);
    EXPECT_EQ(keep, expected_keep) << classified.Name();
  }
}

TEST(BaFilterTest, LongRecordingsRebaseTheSurface) {
  // Bursts 10 minutes apart cross the int32 time range of the surface several times.
  std::vector<Event> events;
  Rng rng(3, "rebase");
  for (int burst = 0; burst < 8; ++burst) {
    const int64_t t0 = int64_t{burst} * 600'000'000;
    for (int i = 0; i < 500; ++i) {
      events.push_back({t0 + i * 7, static_cast<uint16_t>(60 + rng.Below(5)),
                        static_cast<uint16_t>(60 + rng.Below(5)), true});
    }
  }
  const Params p{9, 2, 2000, false, false};
  CorrelationFilter fast(kDavis240, p);
  ReferenceFilter ref(kDavis240, p);
  std::vector<uint8_t> expected;
  for (const Event& e : events) {
    expected.push_back(ref.Accept(e) ? 1 : 0);
    ASSERT_EQ(fast.Accept(e), expected.back() == 1) << e.t;
  }
  CorrelationFilter classified(kDavis240, p);
  std::vector<uint8_t> keep;
  classified.Classify(events, keep);
  EXPECT_EQ(keep, expected);
  CorrelationFilter processed(kDavis240, p);
  std::vector<Event> kept;
  processed.Process(events, kept);
  std::vector<Event> expected_kept;
  for (std::size_t i = 0; i < events.size(); ++i) {
    if (expected[i] != 0) expected_kept.push_back(events[i]);
  }
  EXPECT_EQ(kept, expected_kept);
  EXPECT_EQ(classified.counters().events_in, events.size());
  EXPECT_EQ(processed.counters().events_in, events.size());
  EXPECT_EQ(classified.counters().events_out, expected_kept.size());
}

TEST(BaFilterTest, OutputIsASortedSubsetAndBatchInvariant) {
  const auto events = RandomClusteredEvents(11, 20000, kDavis240, 30);
  CorrelationFilter whole(kDavis240, {});
  std::vector<Event> out_whole;
  whole.Process(events, out_whole);
  CorrelationFilter batched(kDavis240, {});
  std::vector<Event> out_batched;
  for (std::size_t i = 0; i < events.size(); i += 997) {
    batched.Process(EventSpan(events).subspan(i, std::min<std::size_t>(997, events.size() - i)),
                    out_batched);
  }
  EXPECT_EQ(out_whole, out_batched);
  EXPECT_TRUE(std::is_sorted(out_whole.begin(), out_whole.end(),
                             [](const Event& a, const Event& b) { return a.t < b.t; }));
  EXPECT_TRUE(std::includes(events.begin(), events.end(), out_whole.begin(), out_whole.end(),
                            [](const Event& a, const Event& b) { return a.t < b.t; }));
  EXPECT_EQ(whole.counters().events_in, events.size());
  EXPECT_EQ(whole.counters().events_out, out_whole.size());
}

TEST(BaFilterTest, NoAllocationPerEvent) {
  const auto events = RandomClusteredEvents(5, 50000, kDavis240, 20);
  CorrelationFilter f(kDavis240, {});
  std::vector<Event> out;
  out.reserve(events.size());
  std::vector<uint8_t> keep(events.size());
  testing::AllocationCounter allocations;
  f.Process(events, out);
  f.Classify(events, keep);
  EXPECT_EQ(allocations.count(), 0u);
}

TEST(BaFilterTest, ValidateNamesTheField) {
  auto message = [](Params p) {
    try {
      p.Validate();
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(message({8, 2, 1000, false, false}).find("filter.window"), std::string::npos);
  EXPECT_NE(message({9, 0, 1000, false, false}).find("filter.k"), std::string::npos);
  EXPECT_NE(message({3, 9, 1000, false, false}).find("filter.k"), std::string::npos);
  EXPECT_NE(message({9, 2, 0, false, false}).find("filter.dt_us"), std::string::npos);
  EXPECT_THROW(CorrelationFilter(Resolution{0, 0}, {}), Error);
}

TEST(NoiseInjectionTest, RateAndLabels) {
  std::vector<Event> signal = {{0, 1, 1, true}, {500'000, 2, 2, false}, {1'000'000, 3, 3, true}};
  const auto mixed = synth::InjectShotNoise(signal, kDavis240, 5.0, 42);
  ASSERT_EQ(mixed.events.size(), mixed.is_signal.size());
  std::size_t noise = 0;
  std::size_t on = 0;
  for (std::size_t i = 0; i < mixed.events.size(); ++i) {
    if (mixed.is_signal[i] == 0) {
      ++noise;
      on += mixed.events[i].on ? 1u : 0u;
    }
  }
  // 5 Hz x 43,200 pixels x 1 s: Poisson mean 216,000, sd 465.
  EXPECT_NEAR(static_cast<double>(noise), 216000.0, 2500.0);
  EXPECT_NEAR(static_cast<double>(on) / static_cast<double>(noise), 0.5, 0.01);
  EXPECT_EQ(mixed.events.size() - noise, 3u);
  EXPECT_TRUE(std::is_sorted(mixed.events.begin(), mixed.events.end(),
                             [](const Event& a, const Event& b) { return a.t < b.t; }));
  const auto again = synth::InjectShotNoise(signal, kDavis240, 5.0, 42);
  EXPECT_EQ(again.events, mixed.events);
  const auto other = synth::InjectShotNoise(signal, kDavis240, 5.0, 43);
  EXPECT_NE(other.events, mixed.events);
}

}  // namespace
}  // namespace noctua
