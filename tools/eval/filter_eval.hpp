#pragma once
/// Denoising ROC harness: seeded shot noise injected into real recordings (the DND21 method), the
/// filters swept over dt (and k), and ROC AUC and TPR at 5 % FPR per filter.
///
/// The recording's own events are the signal and the injected events the noise: TPR is the
/// fraction of signal events a filter keeps, FPR the fraction of noise events it keeps.
/// Real recordings carry some sensor noise of their own, which counts as signal here, so a
/// perfect AUC of 1 is out of reach by construction; every filter sees the same input.
///
/// A recording that labels its events (an HDF5 file of `noctua render`, /events/source) keeps
/// its labels: its events labelled signal are the signal and its shot, leak and hot events count
/// as noise beside the injected ones; if it has noise of its own it is also scored as it is (a
/// curve of rate 0, nothing injected). So a simulated run gives the ROC against the truth.
///
/// Beside the filters, a support oracle is a reference ceiling for a 9x9 count of support on the
/// same input: it knows which events are signal, counts only signal events as support, looks
/// before and after each event, and takes the best dt and count threshold. What it cannot
/// separate is the input as such a count sees it: signal events with no signal near them (a
/// recording's own sensor noise among them) and injected events that land on the signal. It is
/// an empirical ceiling, not a proof: a filter counts distinct pixels before the event only, a
/// different statistic, and a score other than a count is not covered.

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "core/ba_filter.hpp"
#include "core/synth/noise.hpp"
#include "tools/eval/metrics.hpp"

namespace noctua::eval {

struct FilterRocOptions {
  /// Recordings, as paths (any format noctua reads).
  std::vector<std::string> recordings;
  std::vector<double> rates_hz = {1.0, 5.0, 10.0};
  std::vector<int64_t> dts_us = {100,    200,    500,     1'000,   2'000,   5'000,    10'000,
                                 20'000, 50'000, 100'000, 200'000, 500'000, 1'000'000};
  /// Filter families, each swept over dts_us: window, k and polarity as in the Params.
  std::vector<CorrelationFilter::Params> filters = DefaultFilters();
  uint64_t seed = 1;
  /// Whether each (recording, rate) also gets the support oracle's curve (SupportOracle).
  bool support_oracle = true;

  static std::vector<CorrelationFilter::Params> DefaultFilters();
};

struct FilterCurve {
  std::string recording;  ///< The recording's file name, with its folder.
  double rate_hz = 0.0;
  CorrelationFilter::Params filter;
  std::string filter_name;
  std::vector<RocPoint> points;  ///< One per dt.
  double auc = 0.0;
  double tpr_at_5pct_fpr = 0.0;
  uint64_t signal_events = 0;
  uint64_t noise_events = 0;      ///< Injected and, for a labelled recording, its own.
  uint64_t own_noise_events = 0;  ///< The labelled recording's shot, leak and hot events.
  bool labelled = false;          ///< Whether the recording's labels set signal and noise.
  /// The support oracle's curve: its points are swept over the support threshold (param) at
  /// filter.dt_us, not over dt; filter.polarity_aware says whether it counted its own polarity
  /// only.
  bool oracle = false;
};

/// The name of the support oracle's curves in the tables.
inline constexpr const char* kSupportOracleName = "oracle: 9x9 signal support";

/// The support oracle on a labelled mix: each event is scored by the number of signal events
/// (itself excepted) in the 9x9 pixels centred on it within dt before or after it, counting
/// either polarity or only its own; its ROC is swept over the score's threshold, and the curve
/// kept is the (dt, polarity) of largest AUC, dt taken from dts_us (increasing). Filters see
/// less (no labels, no future), so their AUC is expected below it. Throws noctua::Error for an
/// empty or unsorted dts_us, or flags that do not match the events.
FilterCurve SupportOracle(const synth::LabeledEvents& mixed, Resolution resolution,
                          std::span<const int64_t> dts_us);

/// Shot noise at rate_hz per pixel injected into a recording (synth::InjectShotNoise), each
/// recorded event marked signal as recorded_signal says (one flag per recorded event, 1 for
/// signal) and each injected one as noise.
synth::LabeledEvents InjectIntoLabelled(std::span<const Event> recorded,
                                        std::span<const uint8_t> recorded_signal,
                                        Resolution resolution, double rate_hz, uint64_t seed);

/// Runs every (recording, rate, filter) curve; deterministic for a given seed. Throws
/// noctua::Error naming the file for an unreadable recording or a labelled one whose label
/// count is not its event count.
std::vector<FilterCurve> RunFilterRoc(const FilterRocOptions& options);

/// A Markdown table: per recording and rate, each filter's AUC and TPR at 5 % FPR, best first.
std::string FilterRocMarkdown(const std::vector<FilterCurve>& curves);

/// The same as a summary table over recordings: mean AUC per (rate, filter).
std::string FilterRocSummaryMarkdown(const std::vector<FilterCurve>& curves);

}  // namespace noctua::eval
