#include "tools/eval/filter_eval.hpp"

#include <algorithm>
#include <array>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <sstream>

#include "core/check.hpp"
#include "core/io/event_reader.hpp"
#include "core/random.hpp"
#include "core/synth/noise.hpp"

namespace noctua::eval {

namespace {
/// /events/source of a signal event (sim::EventSource::kSignal, which this library does not
/// link).
constexpr uint8_t kSignalSource = 0;

/// The operating point at which kept_noise of n_noise noise events and kept_signal of n_signal
/// signal events are kept (a rate of 0 where there are none).
RocPoint Point(double param, uint64_t kept_noise, uint64_t n_noise, uint64_t kept_signal,
               uint64_t n_signal) {
  const auto rate = [](uint64_t kept, uint64_t n) {
    return n == 0 ? 0.0 : static_cast<double>(kept) / static_cast<double>(n);
  };
  return {param, rate(kept_noise, n_noise), rate(kept_signal, n_signal)};
}
}  // namespace

std::vector<CorrelationFilter::Params> FilterRocOptions::DefaultFilters() {
  std::vector<CorrelationFilter::Params> filters;
  for (int k : {1, 2, 3, 4, 6, 8}) filters.push_back({9, k, 0, false, false});
  for (int k : {2, 4}) filters.push_back({9, k, 0, true, false});
  filters.push_back(CorrelationFilter::BafParams(0));
  for (int k : {2, 3, 4}) filters.push_back(CorrelationFilter::StcfParams(k, 0));
  return filters;
}

synth::LabeledEvents InjectIntoLabelled(std::span<const Event> recorded,
                                        std::span<const uint8_t> recorded_signal,
                                        Resolution resolution, double rate_hz, uint64_t seed) {
  NOCTUA_THROW_UNLESS(recorded_signal.size() == recorded.size(),
                      "InjectIntoLabelled: " << recorded_signal.size() << " flags for "
                                             << recorded.size() << " events");
  synth::LabeledEvents mixed = synth::InjectShotNoise(recorded, resolution, rate_hz, seed);
  // The merge keeps the recording's order, so its k-th event is the k-th one marked.
  std::size_t k = 0;
  for (uint8_t& is_signal : mixed.is_signal) {
    if (is_signal != 0) is_signal = recorded_signal[k++];
  }
  return mixed;
}

FilterCurve SupportOracle(const synth::LabeledEvents& mixed, Resolution resolution,
                          std::span<const int64_t> dts_us) {
  NOCTUA_THROW_UNLESS(
      !dts_us.empty() && std::is_sorted(dts_us.begin(), dts_us.end()) && dts_us.front() >= 0,
      "SupportOracle: expected increasing dt values >= 0 (" << dts_us.size() << " given)");
  NOCTUA_THROW_UNLESS(mixed.is_signal.size() == mixed.events.size(),
                      "SupportOracle: " << mixed.is_signal.size() << " flags for "
                                        << mixed.events.size() << " events");
  NOCTUA_THROW_UNLESS(resolution.valid(), "SupportOracle: invalid sensor size");
  const auto cell = [&](int x, int y, bool on) {
    return (static_cast<std::size_t>(y) * static_cast<std::size_t>(resolution.width) +
            static_cast<std::size_t>(x)) *
               2 +
           (on ? 1 : 0);
  };
  // The signal events' times per (pixel, polarity).
  std::vector<std::size_t> begin(resolution.pixels() * 2 + 1, 0);
  for (std::size_t i = 0; i < mixed.events.size(); ++i) {
    const Event& e = mixed.events[i];
    if (mixed.is_signal[i] != 0 && resolution.Contains(e)) ++begin[cell(e.x, e.y, e.on) + 1];
  }
  for (std::size_t c = 1; c < begin.size(); ++c) begin[c] += begin[c - 1];
  std::vector<int64_t> times(begin.back());
  {
    std::vector<std::size_t> next(begin.begin(), begin.end() - 1);
    for (std::size_t i = 0; i < mixed.events.size(); ++i) {
      const Event& e = mixed.events[i];
      if (mixed.is_signal[i] != 0 && resolution.Contains(e))
        times[next[cell(e.x, e.y, e.on)]++] = e.t;
    }
  }
  // Already in order for a mix sorted by time; sorted anyway, as the searches below need it.
  for (std::size_t c = 0; c + 1 < begin.size(); ++c) {
    std::sort(times.begin() + static_cast<std::ptrdiff_t>(begin[c]),
              times.begin() + static_cast<std::ptrdiff_t>(begin[c + 1]));
  }
  // Histograms of the support, per (same polarity, dt, label); supports above kMax share a bin.
  constexpr int kMax = 255;
  const std::size_t nd = dts_us.size();
  std::vector<std::array<uint64_t, kMax + 1>> hist(2 * nd * 2);
  const auto bin = [&](bool same, std::size_t d, bool signal) -> std::array<uint64_t, kMax + 1>& {
    return hist[((same ? 1 : 0) * nd + d) * 2 + (signal ? 1 : 0)];
  };
  for (auto& h : hist) h.fill(0);
  std::vector<int> any(nd);
  std::vector<int> same(nd);
  constexpr int kWindow = 9;
  constexpr int half = kWindow / 2;
  const int64_t reach = dts_us.back();
  uint64_t n_signal = 0;
  for (std::size_t i = 0; i < mixed.events.size(); ++i) {
    const Event& e = mixed.events[i];
    const bool signal = mixed.is_signal[i] != 0;
    n_signal += signal ? 1 : 0;
    std::fill(any.begin(), any.end(), 0);
    std::fill(same.begin(), same.end(), 0);
    if (resolution.Contains(e)) {
      for (int y = std::max(0, e.y - half); y <= std::min(resolution.height - 1, e.y + half); ++y) {
        for (int x = std::max(0, e.x - half); x <= std::min(resolution.width - 1, e.x + half);
             ++x) {
          for (const bool on : {false, true}) {
            const std::size_t c = cell(x, y, on);
            const auto first = times.begin() + static_cast<std::ptrdiff_t>(begin[c]);
            const auto last = times.begin() + static_cast<std::ptrdiff_t>(begin[c + 1]);
            // A signal event is in its own cell's list once: that entry is not its support.
            bool self = signal && x == e.x && y == e.y && on == e.on;
            for (auto it = std::lower_bound(first, last, e.t - reach);
                 it != last && *it <= e.t + reach; ++it) {
              const int64_t gap = std::abs(*it - e.t);
              if (self && gap == 0) {
                self = false;
                continue;
              }
              const auto d = static_cast<std::size_t>(
                  std::lower_bound(dts_us.begin(), dts_us.end(), gap) - dts_us.begin());
              ++any[d];
              if (on == e.on) ++same[d];
            }
          }
        }
      }
    }
    int any_sum = 0;
    int same_sum = 0;
    for (std::size_t d = 0; d < nd; ++d) {
      any_sum += any[d];
      same_sum += same[d];
      ++bin(false, d, signal)[static_cast<std::size_t>(std::min(any_sum, kMax))];
      ++bin(true, d, signal)[static_cast<std::size_t>(std::min(same_sum, kMax))];
    }
  }
  const uint64_t n_noise = mixed.events.size() - n_signal;
  FilterCurve best;
  best.oracle = true;
  best.filter_name = kSupportOracleName;
  best.filter.window = kWindow;
  best.auc = -1.0;
  for (const bool polarity : {false, true}) {
    for (std::size_t d = 0; d < nd; ++d) {
      const auto& hs = bin(polarity, d, true);
      const auto& hn = bin(polarity, d, false);
      std::vector<RocPoint> points;
      uint64_t kept_signal = 0;
      uint64_t kept_noise = 0;
      for (int k = kMax; k >= 1; --k) {  // kept: support >= k
        kept_signal += hs[static_cast<std::size_t>(k)];
        kept_noise += hn[static_cast<std::size_t>(k)];
        points.push_back(Point(static_cast<double>(k), kept_noise, n_noise, kept_signal, n_signal));
      }
      const double auc = RocAuc(points);
      if (auc > best.auc) {
        best.auc = auc;
        best.tpr_at_5pct_fpr = TprAtFpr(points, 0.05);
        best.points = std::move(points);
        best.filter.dt_us = dts_us[d];
        best.filter.polarity_aware = polarity;
      }
    }
  }
  best.signal_events = n_signal;
  best.noise_events = n_noise;
  return best;
}

std::vector<FilterCurve> RunFilterRoc(const FilterRocOptions& options) {
  std::vector<FilterCurve> curves;
  std::vector<uint8_t> keep;
  for (const std::string& path : options.recordings) {
    Resolution res;
    const std::vector<Event> recorded = io::ReadAllEvents(path, {}, &res);
    const std::filesystem::path p(path);
    const std::string name = (p.parent_path().filename() / p.filename()).string();
    // Whether each recorded event is signal: all of them, unless the file labels them.
    std::vector<uint8_t> recorded_signal(recorded.size(), 1);
    const bool labelled = io::HasEventLabels(path);
    if (labelled) {
      const io::EventLabelColumns labels = io::ReadEventLabels(path);
      NOCTUA_THROW_UNLESS(labels.source.size() == recorded.size(),
                          path << ": " << labels.source.size() << " labels for " << recorded.size()
                               << " events (expected one per event)");
      for (std::size_t i = 0; i < recorded.size(); ++i) {
        recorded_signal[i] = labels.source[i] == kSignalSource ? 1 : 0;
      }
    }
    const auto own_noise = static_cast<uint64_t>(
        std::count(recorded_signal.begin(), recorded_signal.end(), uint8_t{0}));
    std::vector<double> rates;
    const auto& asked = options.rates_hz;
    if (own_noise > 0 && std::find(asked.begin(), asked.end(), 0.0) == asked.end()) {
      rates.push_back(0.0);
    }
    for (double rate : asked) rates.push_back(rate);
    for (double rate : rates) {
      const uint64_t seed = DeriveSeed(options.seed, name + "@" + std::to_string(rate));
      const synth::LabeledEvents mixed =
          InjectIntoLabelled(recorded, recorded_signal, res, rate, seed);
      const auto n_signal = static_cast<uint64_t>(
          std::count(mixed.is_signal.begin(), mixed.is_signal.end(), uint8_t{1}));
      const uint64_t n_noise = mixed.events.size() - n_signal;
      for (CorrelationFilter::Params params : options.filters) {
        FilterCurve curve;
        curve.recording = name;
        curve.rate_hz = rate;
        curve.signal_events = n_signal;
        curve.noise_events = n_noise;
        curve.own_noise_events = own_noise;
        curve.labelled = labelled;
        for (int64_t dt : options.dts_us) {
          params.dt_us = dt;
          CorrelationFilter filter(res, params);
          filter.Classify(mixed.events, keep);
          uint64_t kept_signal = 0;
          uint64_t kept_noise = 0;
          for (std::size_t i = 0; i < keep.size(); ++i) {
            if (keep[i] == 0) continue;
            if (mixed.is_signal[i] != 0) {
              ++kept_signal;
            } else {
              ++kept_noise;
            }
          }
          curve.points.push_back(
              Point(static_cast<double>(dt), kept_noise, n_noise, kept_signal, n_signal));
          curve.filter = params;
          curve.filter_name = filter.Name();
        }
        curve.auc = RocAuc(curve.points);
        curve.tpr_at_5pct_fpr = TprAtFpr(curve.points, 0.05);
        curves.push_back(std::move(curve));
      }
      if (options.support_oracle) {
        FilterCurve bound = SupportOracle(mixed, res, options.dts_us);
        bound.recording = name;
        bound.rate_hz = rate;
        bound.own_noise_events = own_noise;
        bound.labelled = labelled;
        curves.push_back(std::move(bound));
      }
    }
  }
  return curves;
}

namespace {
std::string Fixed(double v, int decimals) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
  return buf;
}
}  // namespace

std::string FilterRocMarkdown(const std::vector<FilterCurve>& curves) {
  std::ostringstream md;
  std::map<std::pair<std::string, double>, std::vector<const FilterCurve*>> groups;
  for (const auto& c : curves) groups[{c.recording, c.rate_hz}].push_back(&c);
  for (auto& [key, group] : groups) {
    std::sort(group.begin(), group.end(),
              [](const FilterCurve* a, const FilterCurve* b) { return a->auc > b->auc; });
    const FilterCurve& first = *group.front();
    md << "\n### " << key.first << ", ";
    if (key.second > 0.0) {
      md << Fixed(key.second, 0) << " Hz/pixel shot noise injected";
    } else {
      md << "as recorded, nothing injected";
    }
    md << " (" << first.signal_events << " signal, " << first.noise_events << " noise events";
    if (first.own_noise_events > 0) {
      md << ", " << first.own_noise_events << " of them labelled noise in the file";
    }
    md << ")\n\n";
    md << "| filter | ROC AUC | TPR at 5 % FPR | best dt (filters: max TPR - FPR; oracle: max AUC) "
          "|\n|---|---|---|---|\n";
    for (const FilterCurve* c : group) {
      const auto best = std::max_element(
          c->points.begin(), c->points.end(),
          [](const RocPoint& a, const RocPoint& b) { return a.tpr - a.fpr < b.tpr - b.fpr; });
      md << "| " << c->filter_name << " | " << Fixed(c->auc, 4) << " | "
         << Fixed(c->tpr_at_5pct_fpr, 4) << " | "
         << Fixed((c->oracle ? static_cast<double>(c->filter.dt_us) : best->param) / 1000.0, 1)
         << " ms" << (c->oracle && c->filter.polarity_aware ? ", own polarity" : "") << " |\n";
    }
  }
  return md.str();
}

std::string FilterRocSummaryMarkdown(const std::vector<FilterCurve>& curves) {
  std::map<double, std::map<std::string, std::pair<double, double>>> sums;  // rate -> name -> sums
  std::map<double, std::map<std::string, int>> counts;
  for (const auto& c : curves) {
    auto& s = sums[c.rate_hz][c.filter_name];
    s.first += c.auc;
    s.second += c.tpr_at_5pct_fpr;
    ++counts[c.rate_hz][c.filter_name];
  }
  std::ostringstream md;
  md << "| noise | filter | mean ROC AUC | mean TPR at 5 % FPR |\n|---|---|---|---|\n";
  for (const auto& [rate, by_name] : sums) {
    std::vector<std::pair<std::string, std::pair<double, double>>> rows;
    for (const auto& [name, s] : by_name) {
      const double n = counts[rate][name];
      rows.push_back({name, {s.first / n, s.second / n}});
    }
    std::sort(rows.begin(), rows.end(),
              [](const auto& a, const auto& b) { return a.second.first > b.second.first; });
    for (const auto& [name, m] : rows) {
      md << "| " << (rate > 0.0 ? Fixed(rate, 0) + " Hz" : std::string("as recorded")) << " | "
         << name << " | " << Fixed(m.first, 4) << " | " << Fixed(m.second, 4) << " |\n";
    }
  }
  return md.str();
}

}  // namespace noctua::eval
