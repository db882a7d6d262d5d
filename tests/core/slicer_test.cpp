#include "core/slicer.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "core/check.hpp"
#include "core/random.hpp"
#include "tests/testing/alloc_counter.hpp"

namespace noctua {
namespace {

/// A closed slice copied out of the slicer, with its events.
struct Closed {
  uint64_t index;
  int64_t t_begin;
  int64_t t_end;
  SliceClose reason;
  uint32_t target;
  std::vector<Event> events;
  friend bool operator==(const Closed&, const Closed&) = default;
};

void Collect(const Slicer& slicer, std::vector<Closed>& out) {
  for (const Slice& s : slicer.completed()) {
    const EventSpan ev = slicer.Events(s);
    out.push_back({s.index, s.t_begin_us, s.t_end_us, s.reason, s.target_events,
                   std::vector<Event>(ev.begin(), ev.end())});
  }
}

std::vector<Event> Regular(int count, int64_t t0, int64_t dt) {
  std::vector<Event> ev;
  for (int i = 0; i < count; ++i) {
    ev.push_back(
        {t0 + i * dt, static_cast<uint16_t>(i % 240), static_cast<uint16_t>(i % 180), i % 2 == 0});
  }
  return ev;
}

Slicer::Params Small(uint32_t n) {
  Slicer::Params p;
  p.events_per_slice = n;
  p.min_events = std::max<uint32_t>(1, n / 4);
  p.max_events = 4 * n;
  p.min_duration_us = 0;
  p.max_duration_us = 1000000;
  return p;
}

TEST(SlicerTest, CountClosesAtTheNthEvent) {
  Slicer slicer(Small(10));
  const auto ev = Regular(35, 0, 100);
  slicer.Feed(ev);
  std::vector<Closed> got;
  Collect(slicer, got);
  ASSERT_EQ(got.size(), 3u);
  for (std::size_t k = 0; k < 3; ++k) {
    EXPECT_EQ(got[k].index, k);
    EXPECT_EQ(got[k].reason, SliceClose::kCount);
    ASSERT_EQ(got[k].events.size(), 10u);
    EXPECT_EQ(got[k].events.front(), ev[10 * k]);
    // Closed at its 10th event's time; the next slice opens there.
    EXPECT_EQ(got[k].t_end, ev[10 * k + 9].t);
    EXPECT_EQ(got[k].t_begin, k == 0 ? 0 : ev[10 * k - 1].t);
  }
  EXPECT_EQ(slicer.open_events(), 5u);
  EXPECT_EQ(slicer.counters().by_count, 3u);
  EXPECT_EQ(slicer.counters().stage.events_in, 35u);
  EXPECT_EQ(slicer.counters().stage.events_out, 30u);
}

TEST(SlicerTest, MinDurationHoldsAFastSliceOpen) {
  Slicer::Params p = Small(10);
  p.min_duration_us = 5000;
  Slicer slicer(p);
  // 100 us apart: 10 events after 900 us, well before the minimum duration.
  slicer.Feed(Regular(120, 0, 100));
  std::vector<Closed> got;
  Collect(slicer, got);
  ASSERT_EQ(got.size(), 2u);
  EXPECT_EQ(got[0].reason, SliceClose::kMinDuration);
  EXPECT_EQ(got[0].t_begin, 0);
  EXPECT_EQ(got[0].t_end, 5000);
  ASSERT_EQ(got[0].events.size(), 50u);  // t = 0 .. 4900; the event at 5000 opens the next
  EXPECT_EQ(got[0].events.back().t, 4900);
  EXPECT_EQ(got[1].t_begin, 5000);
  EXPECT_EQ(got[1].t_end, 10000);
  EXPECT_EQ(got[1].events.size(), 50u);
  // A slice held by the minimum duration also closes on time without events.
  slicer.AdvanceTo(14999);
  EXPECT_TRUE(slicer.completed().empty());
  slicer.AdvanceTo(15000);
  ASSERT_EQ(slicer.completed().size(), 1u);
  EXPECT_EQ(slicer.completed()[0].reason, SliceClose::kMinDuration);
  EXPECT_EQ(slicer.completed()[0].size(), 20u);
  EXPECT_EQ(slicer.completed()[0].t_end_us, 15000);
}

TEST(SlicerTest, MaxDurationClosesAQuietSlice) {
  Slicer::Params p = Small(100);
  p.max_duration_us = 10000;
  Slicer slicer(p);
  slicer.Feed(Regular(5, 0, 100));
  EXPECT_TRUE(slicer.completed().empty());
  slicer.AdvanceTo(35000);
  std::vector<Closed> got;
  Collect(slicer, got);
  ASSERT_EQ(got.size(), 3u);
  EXPECT_EQ(got[0].events.size(), 5u);
  EXPECT_EQ(got[0].reason, SliceClose::kMaxDuration);
  EXPECT_EQ(got[0].t_end, 10000);
  EXPECT_TRUE(got[1].events.empty());
  EXPECT_EQ(got[1].t_begin, 10000);
  EXPECT_EQ(got[2].t_end, 30000);
  EXPECT_EQ(slicer.open_begin_us(), 30000);
  // The next event at 40000 first closes [30000, 40000), then opens a slice at 40000.
  const std::vector<Event> late = {{40000, 1, 1, true}};
  slicer.Feed(late);
  ASSERT_EQ(slicer.completed().size(), 1u);
  EXPECT_EQ(slicer.completed()[0].t_begin_us, 30000);
  EXPECT_EQ(slicer.completed()[0].t_end_us, 40000);
  EXPECT_EQ(slicer.open_events(), 1u);
  EXPECT_EQ(slicer.counters().empty_slices, 3u);
  EXPECT_EQ(slicer.counters().by_max_duration, 4u);
}

TEST(SlicerTest, AQuietNightStillProducesSlicesOnTime) {
  Slicer::Params p;  // defaults: 50 ms maximum
  Slicer slicer(p);
  std::size_t slices = 0;
  auto poll = [&](int64_t t) {
    slicer.AdvanceTo(t);
    for (const Slice& s : slicer.completed()) {
      EXPECT_EQ(s.t_begin_us, static_cast<int64_t>(slices) * 50000);
      EXPECT_EQ(s.duration_us(), 50000);
      EXPECT_EQ(s.reason, SliceClose::kMaxDuration);
      ++slices;
    }
  };
  // 1 s of silence polled every 7 ms: up to 0.994 s, 19 slices have run out ...
  for (int64_t t = 0; t <= 1000000; t += 7000) poll(t);
  EXPECT_EQ(slices, 19u);
  // ... and the 20th, [0.95 s, 1 s), at 1 s.
  poll(1000000);
  EXPECT_EQ(slices, 20u);
}

TEST(SlicerTest, EmptySlicesCanBeCountedWithoutBeingReported) {
  Slicer::Params p = Small(100);
  p.max_duration_us = 10000;
  p.emit_empty = false;
  Slicer slicer(p);
  slicer.Feed(Regular(5, 0, 100));
  slicer.AdvanceTo(35000);
  ASSERT_EQ(slicer.completed().size(), 1u);
  EXPECT_EQ(slicer.completed()[0].size(), 5u);
  EXPECT_EQ(slicer.counters().slices, 3u);
  EXPECT_EQ(slicer.counters().empty_slices, 2u);
}

TEST(SlicerTest, AVeryLongGapIsJumpedOver) {
  Slicer::Params p = Small(100);
  p.max_duration_us = 1000;
  Slicer slicer(p);
  slicer.Feed(Regular(3, 0, 10));
  const std::vector<Event> late = {{int64_t{1} << 40, 2, 2, false}};
  slicer.Feed(late);
  // The slice with 3 events, then kMaxEmptyRun empty ones; the rest of the gap is skipped.
  EXPECT_EQ(slicer.completed().size(), 1u + Slicer::kMaxEmptyRun);
  EXPECT_EQ(slicer.counters().skipped_gaps, 1u);
  EXPECT_EQ(slicer.open_begin_us(), int64_t{1} << 40);
  EXPECT_EQ(slicer.open_events(), 1u);
}

TEST(SlicerTest, NShrinksWithSpeedWithinItsClamps) {
  Slicer::Params p;
  p.events_per_slice = 2000;
  p.reference_speed_px_s = 500.0;
  p.min_events = 500;
  p.max_events = 8000;
  Slicer slicer(p);
  EXPECT_EQ(slicer.target_events(), 2000u);
  slicer.SetMeasuredSpeed(1000.0);
  EXPECT_EQ(slicer.target_events(), 1000u);
  slicer.SetMeasuredSpeed(250.0);
  EXPECT_EQ(slicer.target_events(), 4000u);
  slicer.SetMeasuredSpeed(3000.0);
  EXPECT_EQ(slicer.target_events(), 500u);  // 333 clamped
  slicer.SetMeasuredSpeed(10.0);
  EXPECT_EQ(slicer.target_events(), 8000u);  // 100000 clamped
  slicer.SetMeasuredSpeed(0.0);
  EXPECT_EQ(slicer.target_events(), 8000u);
  slicer.ClearMeasuredSpeed();
  EXPECT_EQ(slicer.target_events(), 2000u);
  EXPECT_LT(slicer.speed_estimate_px_s(), 0.0);
  // Monotone: a faster measured speed never gives a larger N.
  uint32_t last = std::numeric_limits<uint32_t>::max();
  for (double v = 1.0; v < 1e5; v *= 1.3) {
    slicer.SetMeasuredSpeed(v);
    EXPECT_LE(slicer.target_events(), last);
    EXPECT_GE(slicer.target_events(), 500u);
    EXPECT_LE(slicer.target_events(), 8000u);
    last = slicer.target_events();
  }
}

TEST(SlicerTest, SmoothingBlendsSpeeds) {
  Slicer::Params p;
  p.speed_smoothing = 0.5;
  p.reference_speed_px_s = 500.0;
  Slicer slicer(p);
  slicer.SetMeasuredSpeed(1000.0);
  EXPECT_DOUBLE_EQ(slicer.speed_estimate_px_s(), 1000.0);
  slicer.SetMeasuredSpeed(2000.0);
  EXPECT_DOUBLE_EQ(slicer.speed_estimate_px_s(), 1500.0);
  EXPECT_EQ(slicer.target_events(), 667u);  // 2000 * 500 / 1500
}

TEST(SlicerTest, AFasterSpeedClosesTheNextSlicesSooner) {
  Slicer::Params p;
  p.reference_speed_px_s = 500.0;
  p.min_duration_us = 0;
  p.max_duration_us = 10000000;
  Slicer slicer(p);
  slicer.Feed(Regular(2000, 0, 1));
  ASSERT_EQ(slicer.completed().size(), 1u);
  EXPECT_EQ(slicer.completed()[0].size(), 2000u);
  slicer.SetMeasuredSpeed(2000.0);  // N = 500
  slicer.Feed(Regular(2000, 2000, 1));
  ASSERT_EQ(slicer.completed().size(), 4u);
  for (const Slice& s : slicer.completed()) {
    EXPECT_EQ(s.size(), 500u);
    EXPECT_EQ(s.target_events, 500u);
  }
  // A target lowered below the open slice's count closes it at the next call, at its last event.
  slicer.ClearMeasuredSpeed();
  slicer.Feed(Regular(700, 4000, 1));
  EXPECT_TRUE(slicer.completed().empty());
  slicer.SetMeasuredSpeed(2000.0);
  slicer.AdvanceTo(4700);
  ASSERT_EQ(slicer.completed().size(), 1u);
  EXPECT_EQ(slicer.completed()[0].size(), 700u);
  EXPECT_EQ(slicer.completed()[0].reason, SliceClose::kCount);
  EXPECT_EQ(slicer.completed()[0].t_end_us, 4699);
}

TEST(SlicerTest, FlushClosesThePartialSlice) {
  Slicer slicer(Small(10));
  slicer.Feed(Regular(4, 1000, 10));
  slicer.Flush();
  ASSERT_EQ(slicer.completed().size(), 1u);
  EXPECT_EQ(slicer.completed()[0].reason, SliceClose::kFlush);
  EXPECT_EQ(slicer.completed()[0].size(), 4u);
  EXPECT_EQ(slicer.completed()[0].t_begin_us, 1000);
  EXPECT_EQ(slicer.completed()[0].t_end_us, 1030);
  EXPECT_FALSE(slicer.is_open());
  slicer.Flush();
  EXPECT_TRUE(slicer.completed().empty());
  const std::vector<Event> next = {{5000, 3, 3, true}};
  slicer.Feed(next);
  EXPECT_TRUE(slicer.is_open());
  EXPECT_EQ(slicer.open_begin_us(), 5000);
}

TEST(SlicerTest, OutOfOrderEventsAreKeptAndCounted) {
  Slicer slicer(Small(4));
  const std::vector<Event> ev = {
      {100, 0, 0, true}, {200, 0, 0, true}, {150, 0, 0, true}, {300, 0, 0, true}};
  slicer.Feed(ev);
  EXPECT_EQ(slicer.counters().out_of_order, 1u);
  ASSERT_EQ(slicer.completed().size(), 1u);
  EXPECT_EQ(slicer.completed()[0].size(), 4u);
  EXPECT_EQ(slicer.Events(slicer.completed()[0])[2].t, 150);
}

TEST(SlicerTest, BatchSplitDoesNotChangeTheSlices) {
  // A seeded stream with bursts (equal timestamps), steady parts and long silences.
  Rng rng(7, "slicer-test/stream");
  std::vector<Event> ev;
  int64_t t = 5;
  // Regimes of 2000 events: bursts (slices held to the minimum duration), steady (closed by
  // count), sparse (closed by the maximum duration).
  const uint64_t max_dt[3] = {2, 40, 500};
  for (int i = 0; i < 30000; ++i) {
    const uint64_t regime = static_cast<uint64_t>(i / 2000) % 3;
    const double u = rng.Uniform();
    if (u < 0.3) {
      t += 0;  // same timestamp
    } else if (u < 0.999) {
      t += static_cast<int64_t>(rng.Below(max_dt[regime]));
    } else {
      t += 20000 + static_cast<int64_t>(rng.Below(200000));  // silence
    }
    ev.push_back({t, static_cast<uint16_t>(rng.Below(240)), static_cast<uint16_t>(rng.Below(180)),
                  rng.Bernoulli(0.5)});
  }
  Slicer::Params p;
  p.events_per_slice = 700;
  p.min_events = 100;
  p.max_events = 3000;
  p.min_duration_us = 2000;
  p.max_duration_us = 30000;
  auto run = [&](auto&& split) {
    Slicer slicer(p);
    std::vector<Closed> got;
    std::size_t at = 0;
    while (at < ev.size()) {
      const std::size_t n = std::min(split(), ev.size() - at);
      slicer.Feed(EventSpan(ev).subspan(at, n));
      Collect(slicer, got);
      at += n;
    }
    slicer.Flush();
    Collect(slicer, got);
    return got;
  };
  const auto whole = run([] { return std::size_t{1} << 30; });
  ASSERT_GT(whole.size(), 40u);
  std::size_t total = 0;
  for (const Closed& c : whole) total += c.events.size();
  EXPECT_EQ(total, ev.size());  // every event in exactly one slice, in order
  Rng split_rng(11, "slicer-test/split");
  EXPECT_EQ(run([&] { return static_cast<std::size_t>(1 + split_rng.Below(2000)); }), whole);
  EXPECT_EQ(run([] { return std::size_t{1}; }), whole);
  bool saw[4] = {false, false, false, false};
  for (const Closed& c : whole) saw[static_cast<int>(c.reason)] = true;
  EXPECT_TRUE(saw[0] && saw[1] && saw[2] && saw[3]);  // the stream exercises every rule
}

TEST(SlicerTest, ResetStartsOver) {
  Slicer slicer(Small(10));
  const auto ev = Regular(25, 0, 10);
  slicer.Feed(ev);
  slicer.SetMeasuredSpeed(5000.0);
  slicer.Reset();
  EXPECT_FALSE(slicer.is_open());
  EXPECT_EQ(slicer.target_events(), 10u);
  EXPECT_EQ(slicer.counters().slices, 0u);
  slicer.Feed(ev);
  ASSERT_EQ(slicer.completed().size(), 2u);
  EXPECT_EQ(slicer.completed()[0].index, 0u);
}

TEST(SlicerTest, SteadyStateFeedDoesNotAllocate) {
  Slicer slicer;  // N = 2000
  auto ev = Regular(1500, 0, 3);
  slicer.Feed(ev);  // warm-up
  int64_t t = ev.back().t;
  std::size_t slices = 0;
  testing::AllocationCounter counter;
  for (int round = 0; round < 40; ++round) {
    for (auto& e : ev) e.t = (t += 3);
    slicer.Feed(ev);
    slices += slicer.completed().size();
  }
  EXPECT_EQ(counter.count(), 0u);
  EXPECT_EQ(slices, 30u);  // 41 * 1500 / 2000 = 30.75
}

TEST(SlicerTest, ValidateNamesTheField) {
  auto message = [](Slicer::Params p) {
    try {
      p.Validate();
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  Slicer::Params p;
  p.min_events = 0;
  EXPECT_NE(message(p).find("min_events"), std::string::npos);
  p = {};
  p.min_events = 3000;
  EXPECT_NE(message(p).find("min_events = 3000"), std::string::npos);
  p = {};
  p.max_events = 100;
  EXPECT_NE(message(p).find("max_events"), std::string::npos);
  p = {};
  p.reference_speed_px_s = std::nan("");
  EXPECT_NE(message(p).find("reference_speed_px_s"), std::string::npos);
  p = {};
  p.speed_smoothing = 1.0;
  EXPECT_NE(message(p).find("speed_smoothing"), std::string::npos);
  p = {};
  p.min_duration_us = -1;
  EXPECT_NE(message(p).find("min_duration_us"), std::string::npos);
  p = {};
  p.max_duration_us = 500;
  EXPECT_NE(message(p).find("max_duration_us"), std::string::npos);
  p = {};
  p.events_per_slice = 0;
  EXPECT_NE(message(p).find("events_per_slice"), std::string::npos);
  EXPECT_EQ(message(Slicer::Params{}), "");
  p = {};
  p.max_events = 1;
  EXPECT_THROW(Slicer{p}, Error);
  Slicer slicer;
  EXPECT_THROW(slicer.SetMeasuredSpeed(-1.0), Error);
  EXPECT_THROW(slicer.SetMeasuredSpeed(std::numeric_limits<double>::infinity()), Error);
}

}  // namespace
}  // namespace noctua
