#include "tools/eval/filter_eval.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "core/check.hpp"
#include "core/io/event_reader.hpp"
#include "tests/testing/io_helpers.hpp"

namespace noctua::eval {
namespace {

constexpr Resolution kRes{64, 48};

/// A vertical bar sweeping right at 1 px/ms over columns 0..59, a column's pixels firing 1 us
/// apart (label 0, signal), and `noise` isolated events away from the bar and from each other
/// (label 1, shot). Sorted by time.
struct Recording {
  std::vector<Event> events;
  std::vector<uint8_t> source;
};

Recording SweepWithIsolatedNoise(int noise) {
  Recording r;
  for (int x = 0; x < 60; ++x) {
    for (int y = 0; y < kRes.height; ++y) {
      r.events.push_back({1000 * x + y, static_cast<uint16_t>(x), static_cast<uint16_t>(y), true});
      r.source.push_back(0);
    }
  }
  // Noise events 1 ms apart from t = 30.5 ms in column 62, two columns beyond the bar's last,
  // on rows 4 apart.
  for (int i = 0; i < noise; ++i) {
    const int64_t t = 30'000 + 1000 * i + 500;
    const auto x = static_cast<uint16_t>(62);
    const auto y = static_cast<uint16_t>(4 * (i % 12));
    r.events.push_back({t, x, y, false});
    r.source.push_back(1);
  }
  std::vector<std::size_t> order(r.events.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::stable_sort(order.begin(), order.end(),
                   [&](std::size_t a, std::size_t b) { return r.events[a].t < r.events[b].t; });
  Recording sorted;
  for (std::size_t i : order) {
    sorted.events.push_back(r.events[i]);
    sorted.source.push_back(r.source[i]);
  }
  return sorted;
}

std::filesystem::path WriteH5(const std::string& name, const Recording& r, bool labels) {
  const std::filesystem::path path = noctua::testing::TempFile(name, "");
  std::filesystem::remove(path);
  auto writer = io::CreateEventWriter(path, io::Format::kHdf5Dsec, kRes);
  writer->Write(r.events);
  if (labels) {
    const std::vector<int32_t> object(r.events.size(), 0);
    writer->WriteLabels(r.source, object);
  }
  writer->Close();
  return path;
}

FilterRocOptions Options(const std::filesystem::path& path) {
  FilterRocOptions o;
  o.recordings = {path.string()};
  o.rates_hz = {50.0};
  o.dts_us = {200, 2'000, 20'000};
  o.filters = {CorrelationFilter::BafParams(0)};
  o.support_oracle = false;
  return o;
}

TEST(FilterRocTest, ALabelledRecordingIsScoredByItsLabelsAsRecordedAndWithNoiseAdded) {
  const Recording r = SweepWithIsolatedNoise(24);
  const auto own_noise = static_cast<uint64_t>(std::count(r.source.begin(), r.source.end(), 1));
  const std::filesystem::path path = WriteH5("labelled.h5", r, true);
  ASSERT_TRUE(io::HasEventLabels(path));
  const std::vector<FilterCurve> curves = RunFilterRoc(Options(path));
  ASSERT_EQ(curves.size(), 2u);  // as recorded (rate 0), then the asked 50 Hz
  const FilterCurve& recorded = curves[0];
  const FilterCurve& injected = curves[1];
  EXPECT_EQ(recorded.rate_hz, 0.0);
  EXPECT_EQ(injected.rate_hz, 50.0);
  for (const FilterCurve* c : {&recorded, &injected}) {
    EXPECT_TRUE(c->labelled);
    EXPECT_EQ(c->signal_events, r.events.size() - own_noise);
    EXPECT_EQ(c->own_noise_events, own_noise);
  }
  EXPECT_EQ(recorded.noise_events, own_noise);
  EXPECT_GT(injected.noise_events, own_noise + 100);  // 50 Hz over 64 x 48 pixels and 60 ms
  // As recorded, the isolated events never have support and the bar's always do within 2 ms:
  // the middle dt keeps all the signal and none of the noise.
  ASSERT_EQ(recorded.points.size(), 3u);
  EXPECT_DOUBLE_EQ(recorded.points[1].fpr, 0.0);
  EXPECT_GT(recorded.points[1].tpr, 0.99);
  EXPECT_GT(recorded.auc, 0.99);
}

// Each recorded event keeps its own flag through the injection, found by its content (the
// recorded events sit at t = 7 mod 10 us on column 0, which the injected noise, at whole
// microseconds all over the sensor, may share only by chance: such a tie is skipped).
TEST(FilterRocTest, InjectedNoiseKeepsEachRecordedEventsFlag) {
  std::vector<Event> recorded;
  std::vector<uint8_t> flag;
  for (int i = 0; i < 3000; ++i) {
    recorded.push_back({10 * i + 7, 0, static_cast<uint16_t>(i % kRes.height), (i % 3) == 0});
    flag.push_back(static_cast<uint8_t>((i * 7919) % 5 < 2 ? 0 : 1));  // 2 of 5 noise
  }
  const synth::LabeledEvents mixed = InjectIntoLabelled(recorded, flag, kRes, 200.0, 3);
  ASSERT_EQ(mixed.events.size(), mixed.is_signal.size());
  ASSERT_GT(mixed.events.size(), recorded.size() + 10'000);  // 200 Hz x 3072 px x 30 ms
  std::size_t k = 0;
  uint64_t checked = 0;
  uint64_t marked = 0;
  for (std::size_t i = 0; i < mixed.events.size(); ++i) {
    marked += mixed.is_signal[i];
    const Event& e = mixed.events[i];
    if (k < recorded.size() && e.t == recorded[k].t && e.x == recorded[k].x &&
        e.y == recorded[k].y && e.on == recorded[k].on) {
      EXPECT_EQ(mixed.is_signal[i], flag[k]) << "recorded event " << k;
      ++k;
      ++checked;
    }
  }
  EXPECT_EQ(k, recorded.size());
  EXPECT_EQ(checked, recorded.size());
  EXPECT_EQ(marked, static_cast<uint64_t>(std::count(flag.begin(), flag.end(), 1)));
  const std::vector<uint8_t> short_flags(10, 1);
  EXPECT_THROW(InjectIntoLabelled(recorded, short_flags, kRes, 1.0, 3), Error);
}

TEST(FilterRocTest, AnUnlabelledRecordingCountsEveryEventAsSignal) {
  const Recording r = SweepWithIsolatedNoise(24);
  const std::filesystem::path path = WriteH5("unlabelled.h5", r, false);
  ASSERT_FALSE(io::HasEventLabels(path));
  const std::vector<FilterCurve> curves = RunFilterRoc(Options(path));
  ASSERT_EQ(curves.size(), 1u);  // no curve as recorded: there is no noise to score
  EXPECT_FALSE(curves[0].labelled);
  EXPECT_EQ(curves[0].signal_events, r.events.size());
  EXPECT_EQ(curves[0].own_noise_events, 0u);
}

TEST(FilterRocTest, ATextRecordingHasNoLabels) {
  const std::filesystem::path path = noctua::testing::TempFile("events.txt", "0.000001 1 2 1\n");
  EXPECT_FALSE(io::HasEventLabels(path));
}

/// A mix of labelled events, sorted by time.
synth::LabeledEvents Mix(std::vector<std::pair<Event, uint8_t>> labelled) {
  std::stable_sort(labelled.begin(), labelled.end(),
                   [](const auto& a, const auto& b) { return a.first.t < b.first.t; });
  synth::LabeledEvents m;
  for (const auto& [e, s] : labelled) {
    m.events.push_back(e);
    m.is_signal.push_back(s);
  }
  return m;
}

// Signal in pairs of neighbouring pixels 10 us apart, and as many lone signal events; noise far
// from both. The oracle keeps every paired event and no noise at support >= 1, and cannot tell a
// lone signal event from noise: its AUC is 1 - (lone share) / 2 = 0.75. A lone event that
// counted itself as support would raise it to 1.
TEST(SupportOracleTest, LoneSignalEventsCapTheBoundAtOneMinusHalfTheirShare) {
  std::vector<std::pair<Event, uint8_t>> events;
  for (int i = 0; i < 40; ++i) {
    const int64_t t = 100'000 * i;
    events.push_back({{t, 10, 10, true}, 1});
    events.push_back({{t + 10, 11, 10, true}, 1});
    events.push_back({{t + 50'000, 30, 30, true}, 1});  // lone signal
    events.push_back({{t + 50'000, 50, 40, true}, 1});  // lone signal
    events.push_back({{t + 20'000, 55, 5, false}, 0});  // noise
  }
  const std::vector<int64_t> dts = {100, 1'000};
  const FilterCurve c = SupportOracle(Mix(events), kRes, dts);
  EXPECT_TRUE(c.oracle);
  EXPECT_EQ(c.filter_name, kSupportOracleName);
  EXPECT_EQ(c.signal_events, 160u);
  EXPECT_EQ(c.noise_events, 40u);
  EXPECT_NEAR(c.auc, 0.75, 1e-12);
  EXPECT_NEAR(c.tpr_at_5pct_fpr, 0.5 + 0.05 * 0.5, 1e-12);
  EXPECT_EQ(c.filter.dt_us, 100);  // the first dt of the best AUC
}

// The oracle counts only signal as support and looks both ways in time: a noise event next to a
// noise burst gets no support, and the first event of a signal pair is supported by the second.
TEST(SupportOracleTest, CountsOnlySignalAndLooksAhead) {
  std::vector<std::pair<Event, uint8_t>> events;
  for (int i = 0; i < 20; ++i) {
    const int64_t t = 100'000 * i;
    events.push_back({{t, 10, 10, true}, 1});
    events.push_back({{t + 300, 12, 12, false}, 1});  // opposite polarity, 2 px away
    for (int j = 0; j < 5; ++j) {  // a noise burst: each supports the others, were they signal
      events.push_back({{t + 50'000 + j, static_cast<uint16_t>(40 + j), 30, true}, 0});
    }
  }
  const std::vector<int64_t> dts = {100, 500};
  const FilterCurve c = SupportOracle(Mix(events), kRes, dts);
  EXPECT_DOUBLE_EQ(c.auc, 1.0);
  EXPECT_EQ(c.filter.dt_us, 500);         // at 100 us the pair is too far apart
  EXPECT_FALSE(c.filter.polarity_aware);  // the pair has both polarities
}

// Same-polarity pairs exactly dt = 100 us apart (support at exactly dt counts), and noise next
// to lone signal events of the other polarity: counting either polarity supports the noise,
// counting its own does not. Own polarity: the pairs kept, lone events and noise not, AUC
// 2/3 + (1/3) / 2. The same from the events in reverse order (the oracle sorts its lists).
TEST(SupportOracleTest, SupportAtExactlyDtCountsAndItsOwnPolarityCanWin) {
  std::vector<std::pair<Event, uint8_t>> events;
  for (int i = 0; i < 30; ++i) {
    const int64_t t = 100'000 * i;
    events.push_back({{t, 10, 10, true}, 1});
    events.push_back({{t + 100, 11, 10, true}, 1});
    events.push_back({{t + 40'000, 30, 30, true}, 0});   // noise
    events.push_back({{t + 40'050, 31, 30, false}, 1});  // lone signal, other polarity
  }
  const std::vector<int64_t> dts = {100, 1'000};
  const synth::LabeledEvents mix = Mix(events);
  const FilterCurve c = SupportOracle(mix, kRes, dts);
  EXPECT_TRUE(c.filter.polarity_aware);
  EXPECT_EQ(c.filter.dt_us, 100);
  EXPECT_NEAR(c.auc, 2.0 / 3.0 + 1.0 / 6.0, 1e-12);
  synth::LabeledEvents reversed;
  reversed.events.assign(mix.events.rbegin(), mix.events.rend());
  reversed.is_signal.assign(mix.is_signal.rbegin(), mix.is_signal.rend());
  EXPECT_DOUBLE_EQ(SupportOracle(reversed, kRes, dts).auc, c.auc);
}

TEST(SupportOracleTest, BoundsTheFiltersOnInjectedNoise) {
  const Recording r = SweepWithIsolatedNoise(24);
  const std::filesystem::path path = WriteH5("oracle.h5", r, true);
  FilterRocOptions o = Options(path);
  o.support_oracle = true;
  o.filters = {CorrelationFilter::BafParams(0),
               CorrelationFilter::StcfParams(2, 0),
               {9, 2, 0, false, false}};
  const std::vector<FilterCurve> curves = RunFilterRoc(o);
  ASSERT_EQ(curves.size(), 8u);  // (as recorded, 50 Hz) x (three filters, the oracle)
  for (double rate : {0.0, 50.0}) {
    const FilterCurve* bound = nullptr;
    for (const FilterCurve& c : curves) {
      if (c.rate_hz == rate && c.oracle) bound = &c;
    }
    ASSERT_NE(bound, nullptr);
    for (const FilterCurve& c : curves) {
      if (c.rate_hz != rate || c.oracle) continue;
      EXPECT_GE(bound->auc, c.auc) << c.filter_name << " at " << rate << " Hz";
      EXPECT_EQ(bound->signal_events, c.signal_events);
      EXPECT_EQ(bound->noise_events, c.noise_events);
    }
  }
  const std::string md = FilterRocMarkdown(curves);
  EXPECT_NE(md.find(kSupportOracleName), std::string::npos);
}

TEST(SupportOracleTest, RejectsBadArguments) {
  const synth::LabeledEvents m = Mix({{{0, 1, 1, true}, 1}});
  const std::vector<int64_t> unsorted = {1'000, 100};
  EXPECT_THROW(SupportOracle(m, kRes, unsorted), Error);
  EXPECT_THROW(SupportOracle(m, kRes, std::vector<int64_t>{}), Error);
  synth::LabeledEvents bad = m;
  bad.is_signal.clear();
  EXPECT_THROW(SupportOracle(bad, kRes, std::vector<int64_t>{100}), Error);
}

}  // namespace
}  // namespace noctua::eval
