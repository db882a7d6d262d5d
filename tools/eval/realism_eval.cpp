#include "tools/eval/realism_eval.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numeric>

#include "core/check.hpp"
#include "core/io/event_reader.hpp"

namespace noctua::eval {
namespace {

constexpr double kUsPerS = 1e6;

bool Finite(double v) { return std::isfinite(v); }

// The median of values (reordered); 0 when empty.
template <typename T>
double Median(std::vector<T>& values) {
  if (values.empty()) return 0.0;
  const std::size_t mid = values.size() / 2;
  std::nth_element(values.begin(), values.begin() + static_cast<std::ptrdiff_t>(mid), values.end());
  const auto upper = static_cast<double>(values[mid]);
  if (values.size() % 2 == 1) return upper;
  const auto lower = static_cast<double>(
      *std::max_element(values.begin(), values.begin() + static_cast<std::ptrdiff_t>(mid)));
  return 0.5 * (lower + upper);
}

std::string Format(const char* fmt, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, fmt, v);
  return buf;
}

// A short name for a recording: the file's stem, or its folder's name for events.txt, without
// the collection's prefixes and suffixes.
std::string RecordingName(const std::string& rel) {
  const std::filesystem::path path(rel);
  std::string name = path.stem().string();
  if (name == "events") name = path.parent_path().filename().string();
  for (const std::string prefix : {"davis240c_ecd_"}) {
    if (name.starts_with(prefix)) name = name.substr(prefix.size());
  }
  for (const std::string suffix : {"_chunk", "_events"}) {
    if (name.ends_with(suffix)) name = name.substr(0, name.size() - suffix.size());
  }
  return name;
}

// Events of each EventSource among those of events inside the window and the mask.
void CountBySource(EventSpan events, std::span<const sim::EventLabel> labels, Resolution resolution,
                   std::span<const uint8_t> mask, int64_t t0_us, int64_t t1_us,
                   uint64_t (&by_source)[4]) {
  std::fill(std::begin(by_source), std::end(by_source), 0);
  for (std::size_t i = 0; i < events.size(); ++i) {
    const Event& e = events[i];
    if (e.t < t0_us || e.t >= t1_us) continue;
    const std::size_t p =
        static_cast<std::size_t>(e.y) * static_cast<std::size_t>(resolution.width) + e.x;
    if (!mask.empty() && mask[p] == 0) continue;
    ++by_source[static_cast<std::size_t>(labels[i].source)];
  }
}

}  // namespace

LogHistogram LogHistogram::Make(double min, double max, int bins_per_decade) {
  NOCTUA_THROW_UNLESS(Finite(min) && min > 0.0, "histogram: min: expected > 0, got " << min);
  NOCTUA_THROW_UNLESS(Finite(max) && max > min,
                      "histogram: max: expected > min (" << min << "), got " << max);
  NOCTUA_THROW_UNLESS(bins_per_decade > 0 && bins_per_decade <= 100,
                      "histogram: bins_per_decade: expected 1..100, got " << bins_per_decade);
  LogHistogram h;
  const double decades = std::log10(max / min);
  const auto bins = static_cast<std::size_t>(std::ceil(decades * bins_per_decade - 1e-9));
  h.edges.resize(bins + 1);
  for (std::size_t i = 0; i <= bins; ++i) {
    h.edges[i] = min * std::pow(10.0, static_cast<double>(i) / bins_per_decade);
  }
  h.counts.assign(bins, 0);
  return h;
}

void LogHistogram::Add(double value) {
  if (!(value >= edges.front())) {
    ++below;
    return;
  }
  if (value >= edges.back()) {
    ++above;
    return;
  }
  const double per_decade =
      static_cast<double>(counts.size()) / std::log10(edges.back() / edges.front());
  auto i = static_cast<std::size_t>(std::log10(value / edges.front()) * per_decade);
  i = std::min(i, counts.size() - 1);
  // The logarithm may land one bin off near an edge.
  while (i > 0 && value < edges[i]) --i;
  while (i + 1 < counts.size() && value >= edges[i + 1]) ++i;
  ++counts[i];
}

uint64_t LogHistogram::total() const {
  return std::accumulate(counts.begin(), counts.end(), below + above);
}

std::vector<double> LogHistogram::Fractions() const {
  std::vector<double> out(counts.size(), 0.0);
  const uint64_t n = total();
  if (n == 0) return out;
  for (std::size_t i = 0; i < counts.size(); ++i) {
    out[i] = static_cast<double>(counts[i]) / static_cast<double>(n);
  }
  return out;
}

std::vector<double> LogHistogram::Ccdf() const {
  std::vector<double> out(edges.size(), 0.0);
  const uint64_t n = total();
  if (n == 0) return out;
  uint64_t at_or_above = above;
  out.back() = static_cast<double>(at_or_above) / static_cast<double>(n);
  for (std::size_t i = counts.size(); i-- > 0;) {
    at_or_above += counts[i];
    out[i] = static_cast<double>(at_or_above) / static_cast<double>(n);
  }
  return out;
}

void NoiseStatsOptions::Validate() const {
  NOCTUA_THROW_UNLESS(Finite(rate_min_hz) && rate_min_hz > 0.0,
                      "stats.rate_min_hz: expected > 0 Hz, got " << rate_min_hz);
  NOCTUA_THROW_UNLESS(
      Finite(rate_max_hz) && rate_max_hz > rate_min_hz,
      "stats.rate_max_hz: expected > rate_min_hz (" << rate_min_hz << " Hz), got " << rate_max_hz);
  NOCTUA_THROW_UNLESS(rate_bins_per_decade > 0 && rate_bins_per_decade <= 100,
                      "stats.rate_bins_per_decade: expected 1..100, got " << rate_bins_per_decade);
  NOCTUA_THROW_UNLESS(Finite(iei_min_s) && iei_min_s > 0.0,
                      "stats.iei_min_s: expected > 0 s, got " << iei_min_s);
  NOCTUA_THROW_UNLESS(
      Finite(iei_max_s) && iei_max_s > iei_min_s,
      "stats.iei_max_s: expected > iei_min_s (" << iei_min_s << " s), got " << iei_max_s);
  NOCTUA_THROW_UNLESS(iei_bins_per_decade > 0 && iei_bins_per_decade <= 100,
                      "stats.iei_bins_per_decade: expected 1..100, got " << iei_bins_per_decade);
  NOCTUA_THROW_UNLESS(Finite(hot_factor) && hot_factor > 1.0,
                      "stats.hot_factor: expected > 1, got " << hot_factor);
}

NoiseStats ComputeNoiseStats(EventSpan events, Resolution resolution, std::span<const uint8_t> mask,
                             int64_t t0_us, int64_t t1_us, const NoiseStatsOptions& options) {
  options.Validate();
  NOCTUA_THROW_UNLESS(resolution.valid(),
                      "stats: resolution: expected a positive size, got " << resolution.ToString());
  const std::size_t n = resolution.pixels();
  NOCTUA_THROW_UNLESS(mask.empty() || mask.size() == n,
                      "stats: mask: expected " << n << " entries (" << resolution.ToString()
                                               << ") or none, got " << mask.size());
  NOCTUA_THROW_UNLESS(t1_us > t0_us,
                      "stats: window: expected t1 > t0, got [" << t0_us << ", " << t1_us << ") us");
  NoiseStats s;
  s.duration_s = static_cast<double>(t1_us - t0_us) / kUsPerS;
  s.rate_hist =
      LogHistogram::Make(options.rate_min_hz, options.rate_max_hz, options.rate_bins_per_decade);
  s.iei_hist =
      LogHistogram::Make(options.iei_min_s, options.iei_max_s, options.iei_bins_per_decade);

  constexpr int64_t kNone = std::numeric_limits<int64_t>::min();
  std::vector<uint32_t> count(n, 0);
  std::vector<int64_t> last(n, kNone);
  std::vector<int64_t> intervals;
  int64_t previous = std::numeric_limits<int64_t>::min();
  for (std::size_t i = 0; i < events.size(); ++i) {
    const Event& e = events[i];
    NOCTUA_THROW_UNLESS(resolution.Contains(e),
                        "stats: event " << i << " at (" << e.x << ", " << e.y << ") lies off the "
                                        << resolution.ToString() << " sensor");
    NOCTUA_THROW_UNLESS(e.t >= previous, "stats: events: expected sorted by time, event "
                                             << i << " at " << e.t << " us follows one at "
                                             << previous << " us");
    previous = e.t;
    if (e.t < t0_us || e.t >= t1_us) continue;
    const std::size_t p =
        static_cast<std::size_t>(e.y) * static_cast<std::size_t>(resolution.width) + e.x;
    if (!mask.empty() && mask[p] == 0) continue;
    ++s.events;
    if (e.on) {
      ++s.on_events;
    } else {
      ++s.off_events;
    }
    ++count[p];
    if (last[p] != kNone) {
      const int64_t dt = e.t - last[p];
      intervals.push_back(dt);
      s.iei_hist.Add(static_cast<double>(dt) / kUsPerS);
    }
    last[p] = e.t;
  }

  std::vector<double> rates;
  rates.reserve(n);
  uint64_t silent = 0;
  for (std::size_t p = 0; p < n; ++p) {
    if (!mask.empty() && mask[p] == 0) continue;
    const double rate = count[p] / s.duration_s;
    rates.push_back(rate);
    s.rate_hist.Add(rate);
    if (count[p] == 0) ++silent;
  }
  s.pixels = rates.size();
  if (s.pixels > 0) {
    s.mean_rate_hz = static_cast<double>(s.events) / (static_cast<double>(s.pixels) * s.duration_s);
    s.silent_fraction = static_cast<double>(silent) / static_cast<double>(s.pixels);
  }
  s.on_off_ratio =
      s.off_events > 0 ? static_cast<double>(s.on_events) / static_cast<double>(s.off_events) : 0.0;
  std::vector<double> sorted_rates = rates;
  s.median_rate_hz = Median(sorted_rates);
  s.hot_threshold_hz = options.hot_factor * std::max(s.median_rate_hz, 1.0 / s.duration_s);
  for (const double r : rates) {
    if (r > s.hot_threshold_hz) ++s.hot_pixels;
  }
  s.intervals = intervals.size();
  s.iei_median_s = Median(intervals) / kUsPerS;
  return s;
}

void QuietRegionOptions::Validate() const {
  NOCTUA_THROW_UNLESS(block > 0, "quiet.block: expected a block side > 0 pixels, got " << block);
  NOCTUA_THROW_UNLESS(Finite(fraction) && fraction > 0.0 && fraction <= 1.0,
                      "quiet.fraction: expected a fraction in (0, 1], got " << fraction);
}

QuietRegion SelectQuietRegion(EventSpan events, Resolution resolution,
                              const QuietRegionOptions& options) {
  options.Validate();
  NOCTUA_THROW_UNLESS(resolution.valid(),
                      "quiet: resolution: expected a positive size, got " << resolution.ToString());
  QuietRegion q;
  q.blocks_x = resolution.width / options.block;
  q.blocks_y = resolution.height / options.block;
  NOCTUA_THROW_UNLESS(q.blocks_x > 0 && q.blocks_y > 0,
                      "quiet.block: expected a block side of at most the sensor's "
                          << resolution.ToString() << ", got " << options.block);
  const auto blocks = static_cast<std::size_t>(q.blocks_x) * static_cast<std::size_t>(q.blocks_y);
  std::vector<uint64_t> count(blocks, 0);
  for (std::size_t i = 0; i < events.size(); ++i) {
    const Event& e = events[i];
    NOCTUA_THROW_UNLESS(resolution.Contains(e),
                        "quiet: event " << i << " at (" << e.x << ", " << e.y << ") lies off the "
                                        << resolution.ToString() << " sensor");
    const int bx = e.x / options.block;
    const int by = e.y / options.block;
    if (bx >= q.blocks_x || by >= q.blocks_y) continue;
    ++count[static_cast<std::size_t>(by) * static_cast<std::size_t>(q.blocks_x) +
            static_cast<std::size_t>(bx)];
  }
  std::vector<uint32_t> order(blocks);
  std::iota(order.begin(), order.end(), 0u);
  std::stable_sort(order.begin(), order.end(),
                   [&](uint32_t a, uint32_t b) { return count[a] < count[b]; });
  const auto k = std::clamp<std::size_t>(
      static_cast<std::size_t>(std::lround(options.fraction * static_cast<double>(blocks))), 1,
      blocks);
  q.blocks.assign(order.begin(), order.begin() + static_cast<std::ptrdiff_t>(k));
  std::sort(q.blocks.begin(), q.blocks.end());
  q.max_block_events = count[order[k - 1]];
  q.median_block_events = count[order[blocks / 2]];
  q.mask.assign(resolution.pixels(), 0);
  for (const uint32_t b : q.blocks) {
    const int bx = static_cast<int>(b % static_cast<uint32_t>(q.blocks_x));
    const int by = static_cast<int>(b / static_cast<uint32_t>(q.blocks_x));
    for (int y = by * options.block; y < (by + 1) * options.block; ++y) {
      for (int x = bx * options.block; x < (bx + 1) * options.block; ++x) {
        q.mask[static_cast<std::size_t>(y) * static_cast<std::size_t>(resolution.width) +
               static_cast<std::size_t>(x)] = 1;
      }
    }
  }
  return q;
}

SimulatedStream SimulateStaticScene(const sim::EventEmulator::Params& params, Resolution resolution,
                                    double lux, double duration_s, double sample_interval_s,
                                    uint64_t seed) {
  NOCTUA_THROW_UNLESS(Finite(lux) && lux >= 0.0, "static scene: lux: expected >= 0, got " << lux);
  NOCTUA_THROW_UNLESS(
      Finite(duration_s) && duration_s > 0.0 && duration_s <= 3600.0,
      "static scene: duration_s: expected 0 < duration <= 3600 s, got " << duration_s);
  NOCTUA_THROW_UNLESS(
      Finite(sample_interval_s) && sample_interval_s >= 1e-6 && sample_interval_s <= duration_s,
      "static scene: sample_interval_s: expected 1 us .. duration (" << duration_s << " s), got "
                                                                     << sample_interval_s);
  sim::EventEmulator emulator(resolution, params, seed);
  const std::vector<float> image(resolution.pixels(), static_cast<float>(lux));
  const auto step_ns = static_cast<int64_t>(std::llround(sample_interval_s * 1e9));
  const auto end_ns = static_cast<int64_t>(std::llround(duration_s * 1e9));
  SimulatedStream out;
  for (int64_t t_ns = 0;; t_ns += step_ns) {
    const int64_t t = std::min(t_ns, end_ns);
    emulator.Process(sim::IlluminanceSample{t, image, {}}, out.events, &out.labels);
    if (t == end_ns) break;
  }
  emulator.Flush(out.events, &out.labels);
  const auto hot = emulator.noise().hot_pixels();
  out.hot_pixels.assign(hot.begin(), hot.end());
  out.shot_rate_hz = emulator.noise().ShotRateHz(lux);
  out.leak_rate_hz = emulator.noise().LeakRateHz(lux);
  return out;
}

std::vector<std::string> RealismOptions::DefaultRecordings() {
  return {"davis240c_edat24_hand_tasks_npy/idle_example_events.npy",
          "davis240c_edat24_hand_tasks_npy/pick_example_events.npy",
          "davis240c_edat24_hand_tasks_npy/place_example_events.npy",
          "davis240c_edat24_hand_tasks_npy/screw_example_events.npy",
          "davis240c_ecd_slider_depth_chunk/events.txt",
          "davis240c_ecd_rotation_chunks/shapes_rotation/events.txt",
          "davis240c_ecd_rotation_chunks/dynamic_rotation/events.txt",
          "davis240c_ecd_rotation_chunks/poster_rotation/events.txt",
          "davis240c_ecd_rotation_chunks/boxes_rotation/events.txt"};
}

void RealismOptions::Validate() const {
  for (const double e : lux) {
    NOCTUA_THROW_UNLESS(Finite(e) && e >= 0.0, "realism.lux: expected values >= 0, got " << e);
  }
  NOCTUA_THROW_UNLESS(Finite(contrast_lux) && contrast_lux >= 0.0,
                      "realism.contrast_lux: expected >= 0, got " << contrast_lux);
  NOCTUA_THROW_UNLESS(Finite(sim_duration_s) && sim_duration_s > 0.0,
                      "realism.sim_duration_s: expected > 0 s, got " << sim_duration_s);
  NOCTUA_THROW_UNLESS(
      Finite(sample_interval_s) && sample_interval_s > 0.0 && sample_interval_s <= sim_duration_s,
      "realism.sample_interval_s: expected 0 < interval <= sim_duration_s, got "
          << sample_interval_s);
  NOCTUA_THROW_UNLESS(Finite(dnd21_shot_hz) && dnd21_shot_hz > 0.0,
                      "realism.dnd21_shot_hz: expected > 0 Hz, got " << dnd21_shot_hz);
  NOCTUA_THROW_UNLESS(Finite(dnd21_leak_hz) && dnd21_leak_hz > 0.0,
                      "realism.dnd21_leak_hz: expected > 0 Hz, got " << dnd21_leak_hz);
  quiet.Validate();
  stats.Validate();
}

RealismReport RunRealism(const RealismOptions& options) {
  options.Validate();
  RealismReport report;
  const Resolution res = kDavis240;
  const auto sim_end_us = static_cast<int64_t>(std::llround(options.sim_duration_s * kUsPerS));

  auto simulated = [&](const std::string& preset, double lux, bool quiet_too) {
    const SimulatedStream stream =
        SimulateStaticScene(sim::EventEmulator::Preset(preset), res, lux, options.sim_duration_s,
                            options.sample_interval_s, options.seed);
    std::vector<std::pair<std::string, std::vector<uint8_t>>> regions;
    regions.emplace_back("all pixels (uniform scene)", std::vector<uint8_t>{});
    if (quiet_too) {
      regions.emplace_back("quiet blocks",
                           SelectQuietRegion(stream.events, res, options.quiet).mask);
    }
    for (const auto& [region, mask] : regions) {
      RealismRow row;
      row.kind = "simulated";
      row.source = preset + ", " + Format("%g", lux) + " lux";
      row.region = region;
      row.stats = ComputeNoiseStats(stream.events, res, mask, 0, sim_end_us, options.stats);
      CountBySource(stream.events, stream.labels, res, mask, 0, sim_end_us, row.by_source);
      row.model_rate_hz = stream.shot_rate_hz + stream.leak_rate_hz;
      report.rows.push_back(std::move(row));
    }
  };
  // The contrast illuminance is always among the simulated ones (its quiet-block selection and
  // the davis240-clean row are compared with it), dark to bright, each once.
  std::vector<double> levels = options.lux;
  levels.push_back(options.contrast_lux);
  std::sort(levels.begin(), levels.end());
  levels.erase(std::unique(levels.begin(), levels.end()), levels.end());
  for (const double lux : levels) {
    simulated("davis240-night", lux, lux == options.contrast_lux);
  }
  simulated("davis240-clean", options.contrast_lux, false);

  for (const auto& [name, rate] :
       std::vector<std::pair<std::string, double>>{{"DND21 shot noise", options.dnd21_shot_hz},
                                                   {"DND21 leak noise", options.dnd21_leak_hz}}) {
    RealismRow row;
    row.kind = "reference";
    row.source = name;
    row.region = "per pixel, low light (published)";
    row.has_stats = false;
    row.reference_rate_hz = rate;
    report.rows.push_back(std::move(row));
  }

  for (const std::string& rel : options.recordings) {
    const std::filesystem::path path = options.data_dir / rel;
    io::ReaderOptions reader_options;
    reader_options.resolution = res;
    auto reader = io::OpenEvents(path, reader_options);
    std::vector<Event> events;
    while (reader->Read(events, 1 << 16) > 0) {
    }
    NOCTUA_THROW_UNLESS(!events.empty(), path.string() << ": expected events, found none");
    for (std::size_t i = 1; i < events.size(); ++i) {
      NOCTUA_THROW_UNLESS(events[i].t >= events[i - 1].t,
                          path.string() << ": event " << i << ": expected times in order, got "
                                        << events[i].t << " us after " << events[i - 1].t << " us");
    }
    const int64_t t0 = events.front().t;
    const int64_t t1 = events.back().t + 1;
    const QuietRegion quiet = SelectQuietRegion(events, res, options.quiet);
    for (const auto& [region, mask] : std::vector<std::pair<std::string, std::span<const uint8_t>>>{
             {"all pixels", {}}, {"quiet blocks", quiet.mask}}) {
      RealismRow row;
      row.kind = "real";
      row.source = RecordingName(rel);
      row.region = region;
      row.stats = ComputeNoiseStats(events, res, mask, t0, t1, options.stats);
      report.rows.push_back(std::move(row));
    }
  }
  return report;
}

std::string RealismTableMarkdown(const RealismReport& report) {
  std::string md =
      "| kind | source | region | pixels | duration s | mean Hz/px | median Hz/px | ON:OFF | "
      "silent % | hot px | IEI median |\n"
      "|---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|\n";
  for (const RealismRow& r : report.rows) {
    md += "| " + r.kind + " | " + r.source + " | " + r.region + " | ";
    if (!r.has_stats) {
      md += "- | - | " + Format("%.3g", r.reference_rate_hz) + " | - | - | - | - | - |\n";
      continue;
    }
    const NoiseStats& s = r.stats;
    md += std::to_string(s.pixels) + " | " + Format("%.3g", s.duration_s) + " | " +
          Format("%.3g", s.mean_rate_hz) + " | " + Format("%.3g", s.median_rate_hz) + " | " +
          (s.off_events > 0 ? Format("%.2f", s.on_off_ratio) : std::string("n/a")) + " | " +
          Format("%.1f", 100.0 * s.silent_fraction) + " | " + std::to_string(s.hot_pixels) + " | " +
          (s.intervals == 0       ? std::string("n/a")
           : s.iei_median_s < 1.0 ? Format("%.3g ms", s.iei_median_s * 1e3)
                                  : Format("%.3g s", s.iei_median_s)) +
          " |\n";
  }
  return md;
}

}  // namespace noctua::eval

namespace noctua::eval {
namespace {

// P(interval < t) for t = 1 ms, 10 ms, 100 ms, 1 s, from the histogram's complementary CDF at
// the nearest edges.
std::vector<double> IntervalCdf(const LogHistogram& h, std::span<const double> at_s) {
  const std::vector<double> ccdf = h.Ccdf();
  std::vector<double> out;
  for (const double t : at_s) {
    std::size_t best = 0;
    for (std::size_t i = 0; i < h.edges.size(); ++i) {
      if (std::fabs(std::log(h.edges[i] / t)) < std::fabs(std::log(h.edges[best] / t))) best = i;
    }
    out.push_back(1.0 - ccdf[best]);
  }
  return out;
}

std::string Percent(double f) { return Format("%.1f %%", 100.0 * f); }

struct Range {
  double lo = std::numeric_limits<double>::infinity();
  double hi = -std::numeric_limits<double>::infinity();
  int n = 0;
  void Add(double v) {
    lo = std::min(lo, v);
    hi = std::max(hi, v);
    ++n;
  }
  [[nodiscard]] std::string Text(const char* fmt) const {
    return n == 1 || Format(fmt, lo) == Format(fmt, hi)
               ? Format(fmt, lo)
               : Format(fmt, lo) + " .. " + Format(fmt, hi);
  }
};

}  // namespace

std::string RealismMarkdown(const RealismReport& report, const RealismOptions& options,
                            std::string_view command) {
  const sim::DavisNoise::Params night = sim::EventEmulator::Preset("davis240-night").noise;
  std::string md =
      "# Realism of the DAVIS-240 noise model\n\nMade by (from the repository root):\n\n";
  md += "```\n" + std::string(command) + "\n```\n\n";
  md +=
      "The noise of a static, uniformly lit scene through the event emulator, against quiet "
      "regions of real DAVIS240C recordings and the DND21 figures for low light. The real "
      "recordings are indoor and bright, so their noise is expected to lie far below the night "
      "figures: the table shows where the model stands, it is not a fit.\n\n";
  md += "## Comparison\n\n" + RealismTableMarkdown(report);
  md +=
      "\nmean: events / (pixels x duration); median: over the region's pixels, silent ones "
      "included; ON:OFF: ON events / OFF events; silent: pixels without an event in the window; "
      "hot px: pixels above " +
      Format("%g", options.stats.hot_factor) +
      " x max(median rate, 1 event / duration); IEI median: the median time between consecutive "
      "events of a pixel, pooled over the region. Reference rows carry their published rate in "
      "the mean column.\n";

  md +=
      "\n## Simulated events by source\n\nRates per pixel (Hz) of the events of each source in "
      "the region and window (the emulator labels every event); model: DavisNoise::ShotRateHz + "
      "LeakRateHz at the scene's illuminance, for a pixel whose spread factor is 1.\n\n"
      "| source | region | signal | shot | leak | hot | shot + leak | model shot + leak | "
      "measured / model |\n|---|---|---:|---:|---:|---:|---:|---:|---:|\n";
  for (const RealismRow& r : report.rows) {
    if (r.kind != "simulated") continue;
    const double px_s = static_cast<double>(r.stats.pixels) * r.stats.duration_s;
    auto rate = [&](int k) {
      return static_cast<double>(r.by_source[static_cast<std::size_t>(k)]) / px_s;
    };
    md += "| " + r.source + " | " + r.region + " | " + Format("%.3g", rate(0)) + " | " +
          Format("%.3g", rate(1)) + " | " + Format("%.3g", rate(2)) + " | " +
          Format("%.3g", rate(3)) + " | " + Format("%.3g", rate(1) + rate(2)) + " | " +
          Format("%.3g", r.model_rate_hz) + " | " +
          (r.model_rate_hz > 0.0 ? Format("%.3f", (rate(1) + rate(2)) / r.model_rate_hz)
                                 : std::string("n/a")) +
          " |\n";
  }

  const double at_s[] = {1e-3, 1e-2, 1e-1, 1.0};
  md +=
      "\n## Inter-event intervals\n\nFraction of the pooled intervals shorter than t (from the "
      "histogram's edges). A Poisson pixel at rate r has 1 - exp(-r t); the reference rows give "
      "that for the DND21 rates.\n\n| source | region | intervals | < 1 ms | < 10 ms | < 100 ms | "
      "< 1 s |\n|---|---|---:|---:|---:|---:|---:|\n";
  for (const RealismRow& r : report.rows) {
    if (!r.has_stats) {
      md +=
          "| Poisson at " + r.source + " rate | " + Format("%g Hz", r.reference_rate_hz) + " | - |";
      for (const double t : at_s)
        md += " " + Percent(1.0 - std::exp(-r.reference_rate_hz * t)) + " |";
      md += "\n";
      continue;
    }
    if (r.stats.intervals == 0) continue;
    md += "| " + r.source + " | " + r.region + " | " + std::to_string(r.stats.intervals) + " |";
    for (const double f : IntervalCdf(r.stats.iei_hist, at_s)) md += " " + Percent(f) + " |";
    md += "\n";
  }

  md += "\n## Definitions\n\n";
  md +=
      "- Simulated: sim::EventEmulator with the `davis240-night` preset (and `davis240-clean` "
      "for contrast) at 240x180, seed " +
      std::to_string(options.seed) +
      ", a constant image of the same illuminance at every "
      "pixel sampled every " +
      Format("%g", options.sample_interval_s * 1e3) + " ms for " +
      Format("%g", options.sim_duration_s) + " s of sensor time; statistics over [0, " +
      Format("%g", options.sim_duration_s) +
      " s). The first sample only sets the pixels' state, so a static scene makes no signal "
      "events: every event is noise.\n";
  md +=
      "- Real: the recordings below, read with noctua::io::OpenEvents; the window runs from "
      "the first to the last event. Quiet region: the " +
      Format("%g", options.quiet.block) + "x" + Format("%g", options.quiet.block) +
      " pixel blocks whose event count over the whole recording lies in the lowest " +
      Format("%g", 100.0 * options.quiet.fraction) +
      " % of the sensor's blocks (the round(fraction x blocks) blocks with the fewest events, "
      "ties to the lower block index). The same selection on the simulated scene "
      "shows its own bias: the quietest blocks of a uniform scene sit below its mean.\n";
  md += "- Recordings: ";
  for (std::size_t i = 0; i < options.recordings.size(); ++i) {
    md += (i > 0 ? ", `" : "`") + options.recordings[i] + "`";
  }
  md +=
      " (DAVIS240C; the EDAT24 hand tasks with a static camera above a workbench, the ECD "
      "chunks with a moving camera).\n";
  md +=
      "- Reference: the DND21 project page of \"Low Cost and Latency Event Camera Background "
      "Activity Denoising\" (Guo et al., sites.google.com/view/dnd21, \"Contributions\") "
      "states that the leak noise rate is about " +
      Format("%g", options.dnd21_leak_hz) + " Hz/pixel and the shot noise rate about " +
      Format("%g", options.dnd21_shot_hz) +
      " Hz/pixel, 50 times higher, and that shot noise dominates the background activity "
      "under low illumination; the same page says the paper supplies raw noise data recorded "
      "under bright and dim lighting. The camera and scene behind the figures are not given "
      "there, and the page gives no ON:OFF ratio, interval distribution or spread, so the "
      "reference rows carry "
      "the rates only. The interval curves drawn for them are those of a Poisson process at "
      "the published rate, not published curves.\n";

  md += "\n## Where the model stands\n\n";
  const RealismRow* darkest = nullptr;
  const RealismRow* brightest = nullptr;
  const RealismRow* contrast = nullptr;
  for (const RealismRow& r : report.rows) {
    if (r.kind != "simulated" || !r.source.starts_with("davis240-night") ||
        !r.region.starts_with("all")) {
      continue;
    }
    if (darkest == nullptr) darkest = &r;
    brightest = &r;
    if (r.source == "davis240-night, " + Format("%g", options.contrast_lux) + " lux") contrast = &r;
  }
  if (darkest != nullptr) {
    md += "- In the dark (" + darkest->source.substr(std::string("davis240-night, ").size()) +
          ") the night preset fires " + Format("%.3g", darkest->stats.mean_rate_hz) +
          " Hz/pixel on average (median " + Format("%.3g", darkest->stats.median_rate_hz) +
          " Hz: the log-normal spread of " + Format("%g", night.shot_spread_decades) +
          " decades puts the mean above the median), " +
          Format("%.2f", darkest->stats.mean_rate_hz / options.dnd21_shot_hz) +
          " times the DND21 shot figure. Its dark shot rate (" + Format("%g", night.shot_rate_hz) +
          " Hz) follows the IEBCS measurement at 0.1 lux (DESIGN.md) and is " +
          Format("%.2g", night.shot_rate_hz / options.dnd21_shot_hz) + " times DND21's " +
          Format("%g", options.dnd21_shot_hz) + " Hz; its dark leak rate (" +
          Format("%g", night.leak_rate_hz) + " Hz) is " +
          Format("%.2g", night.leak_rate_hz / options.dnd21_leak_hz) + " times DND21's " +
          Format("%g", options.dnd21_leak_hz) + " Hz. ON:OFF " +
          Format("%.2f", darkest->stats.on_off_ratio) + " (shot " +
          Format("%g", night.shot_on_off_ratio) + " plus ON-only leak). ";
    const double ratio = darkest->stats.mean_rate_hz / options.dnd21_shot_hz;
    md += ratio < 1.0 ? "The model's dark noise is thus " + Format("%.1f", 1.0 / ratio) +
                            " times below the night figure.\n"
                      : "The model's dark noise is thus " + Format("%.1f", ratio) +
                            " times above the night figure.\n";
  }
  if (brightest != nullptr && brightest != darkest) {
    md += "- Light lowers the shot rate (knee " + Format("%g", night.shot_knee_lux) +
          " lux) "
          "and raises the leak: at " +
          brightest->source.substr(std::string("davis240-night, ").size()) + " the model gives " +
          Format("%.3g", brightest->stats.mean_rate_hz) + " Hz/pixel with ON:OFF " +
          Format("%.2f", brightest->stats.on_off_ratio) + ".\n";
  }
  Range real_rate, real_onoff, real_silent, real_short;
  std::string real_names;
  double longest_short = 0.0;
  for (const RealismRow& r : report.rows) {
    if (r.kind != "real" || r.region != "quiet blocks" || r.stats.duration_s < 1.0) continue;
    real_rate.Add(r.stats.mean_rate_hz);
    if (r.stats.off_events > 0) real_onoff.Add(r.stats.on_off_ratio);
    real_silent.Add(100.0 * r.stats.silent_fraction);
    if (r.stats.intervals > 0) {
      const double f = IntervalCdf(r.stats.iei_hist, std::span<const double>(at_s + 1, 1))[0];
      real_short.Add(100.0 * f);
      longest_short = std::max(longest_short, f);
    }
    real_names += (real_names.empty() ? "" : ", ") + r.source;
  }
  if (real_rate.n > 0) {
    md += "- The quiet blocks of the recordings at least 1 s long (" + real_names +
          ", static camera) fire " + real_rate.Text("%.2g") + " Hz/pixel with " +
          real_silent.Text("%.0f") + " % of their pixels silent";
    if (darkest != nullptr && real_rate.hi > 0.0) {
      md += ": " + Format("%.0f", darkest->stats.mean_rate_hz / real_rate.hi) + " to " +
            (real_rate.lo > 0.0 ? Format("%.0f", darkest->stats.mean_rate_hz / real_rate.lo)
                                : std::string("infinitely many")) +
            " times less than the simulated dark scene";
      if (real_rate.hi < options.dnd21_leak_hz) md += ", and below even the DND21 leak figure";
    }
    md +=
        ". That is expected of an indoor, brightly lit bench (and of whatever biases the "
        "recordings used), and it is no evidence against the night figures: these recordings "
        "do not measure night noise.\n";
    if (real_onoff.n > 0 && real_onoff.lo >= 5.0) {
      md += "- Their ON:OFF ratio is " + real_onoff.Text("%.0f") +
            ": nearly every quiet-region event is ON, as the leak (ON drift) noise is, and the "
            "shot noise (ON:OFF " +
            Format("%g", night.shot_on_off_ratio) +
            " in the model) is nearly absent, as it should be in bright light. The model agrees "
            "in kind: its brightest row has ON:OFF " +
            (brightest != nullptr ? Format("%.1f", brightest->stats.on_off_ratio) : "n/a") +
            ", rising with light as the leak takes over.\n";
    }
    if (real_short.n > 0 && contrast != nullptr) {
      const double sim_short =
          IntervalCdf(contrast->stats.iei_hist, std::span<const double>(at_s + 1, 1))[0];
      md += "- Interval shape: " + real_short.Text("%.0f") +
            " % of the real quiet-region intervals are shorter than 10 ms, against " +
            Percent(sim_short) + " for the simulated scene at " +
            Format("%g", options.contrast_lux) +
            " lux, whose intervals follow the Poisson shape (one mode near 1 / rate, widened by "
            "the per-pixel spread of rates). The real background comes partly in bursts of a "
            "few events within milliseconds (most likely residual edges of small motions that "
            "reach the quiet blocks); "
            "the model's noise has no such bursts. The real intervals are also cut off at the "
            "recordings' length.\n";
    }
  }
  Range short_ms, short_hz;
  std::string short_names;
  for (const RealismRow& r : report.rows) {
    if (r.kind != "real" || r.region != "quiet blocks" || r.stats.duration_s >= 1.0) continue;
    short_ms.Add(r.stats.duration_s * 1e3);
    short_hz.Add(1.0 / r.stats.duration_s);
    short_names += (short_names.empty() ? "" : ", ") + r.source;
  }
  if (short_ms.n > 0) {
    md += "- The recordings shorter than 1 s (" + short_names + ") last " + short_ms.Text("%.0f") +
          " ms, with a moving camera: one event in a pixel is already " + short_hz.Text("%.0f") +
          " Hz, so their quiet blocks (mostly silent) bound nothing at noise rates, and their "
          "events are scene edges rather than noise. They are listed for completeness only.\n";
  }
  Range sim_hot, real_below_1ms, real_first_pct_ms, quiet_hot;
  for (const RealismRow& r : report.rows) {
    if (r.kind == "simulated" && r.source.starts_with("davis240-night") &&
        r.region.starts_with("all")) {
      sim_hot.Add(static_cast<double>(r.stats.hot_pixels));
    }
    if (r.kind == "real" && r.region == "quiet blocks") {
      quiet_hot.Add(static_cast<double>(r.stats.hot_pixels));
    }
    if (r.kind == "real" && r.region == "all pixels" && r.stats.intervals > 0) {
      real_below_1ms.Add(100.0 *
                         IntervalCdf(r.stats.iei_hist, std::span<const double>(at_s, 1))[0]);
      // The first edge below which 1 % of the intervals lie.
      const std::vector<double> ccdf = r.stats.iei_hist.Ccdf();
      std::size_t i = 0;
      while (i + 1 < ccdf.size() && 1.0 - ccdf[i] < 0.01) ++i;
      real_first_pct_ms.Add(r.stats.iei_hist.edges[i] * 1e3);
    }
  }
  if (sim_hot.n > 0) {
    md += "- Hot pixels: the simulated rows find " + sim_hot.Text("%.0f") + " of the model's " +
          std::to_string(night.hot_pixels) +
          " hot pixels (the shoulder of intervals under a few ms in the brighter simulated rows "
          "comes from them); in the real \"all pixels\" rows "
          "the pixels above the hot threshold are those on moving edges (the arm, the scene), "
          "not hot pixels" +
          (quiet_hot.n > 0 ? ", and the quiet blocks have " + quiet_hot.Text("%.0f") + " hot pixels"
                           : "") +
          ".\n";
  }
  if (real_below_1ms.n > 0) {
    md += "- Dead time: in the real recordings " + real_below_1ms.Text("%.2f") +
          " % of the intervals are shorter than 1 ms, and the shortest 1 % end at " +
          real_first_pct_ms.Text("%.2g") +
          " ms (histogram edges): these recordings' pixels stay blind for longer than the "
          "model's " +
          Format("%g", sim::EventEmulator::Params{}.refractory_s * 1e3) +
          " ms refractory period (a bias setting of the recordings, or a longer real dead "
          "time).\n";
  }
  for (const RealismRow& r : report.rows) {
    if (r.kind == "simulated" && r.source.starts_with("davis240-clean") &&
        r.stats.mean_rate_hz == 0.0) {
      md +=
          "- davis240-clean has no noise sources, and its static scene gives no events: every "
          "event of the night rows is model noise.\n";
      break;
    }
  }
  return md;
}

}  // namespace noctua::eval
