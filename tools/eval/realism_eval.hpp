#pragma once
/// Realism of the DAVIS-240 noise model: the statistics of a static scene's events (per-pixel
/// rate histogram, inter-event intervals, ON:OFF ratio, silent and hot pixels), for the emulator
/// on a uniform dark scene, for quiet regions of real recordings and for published figures.
///
/// Statistics are over a region (a pixel mask) and a time window [t0, t1). A pixel's rate is its
/// event count over the window's length; the inter-event intervals are pooled over the region's
/// pixels (the time from one event of a pixel to its next). A quiet region of a recording is the
/// set of block x block pixel blocks whose event count over the whole recording lies in the
/// lowest fraction of all full blocks (the round(fraction * blocks) blocks with the fewest
/// events, ties to the lower block index, at least one).

#include <cstdint>
#include <filesystem>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "core/types.hpp"
#include "sim/event_emulator.hpp"

namespace noctua::eval {

/// A histogram on logarithmic bins: edges min * 10^(i / bins_per_decade), i = 0 .. bins.
struct LogHistogram {
  std::vector<double> edges;     ///< bins + 1 edges, increasing.
  std::vector<uint64_t> counts;  ///< One per bin: values in [edges[i], edges[i + 1]).
  uint64_t below = 0;            ///< Values below edges.front() (zero included).
  uint64_t above = 0;            ///< Values at or above edges.back().

  /// Edges from min to max (> min > 0) with the given number of bins per decade; max is rounded
  /// up to a whole bin. Throws noctua::Error for bad bounds.
  static LogHistogram Make(double min, double max, int bins_per_decade);
  void Add(double value);
  [[nodiscard]] uint64_t total() const;
  /// counts[i] / total() (all zero when empty): the fraction of values in each bin.
  [[nodiscard]] std::vector<double> Fractions() const;
  /// The fraction of values >= edges[i], for every edge (the complementary CDF at the edges).
  [[nodiscard]] std::vector<double> Ccdf() const;
};

struct NoiseStatsOptions {
  double rate_min_hz = 0.01;  ///< Per-pixel rate histogram: 0.01 .. 1000 Hz.
  double rate_max_hz = 1000.0;
  int rate_bins_per_decade = 5;
  double iei_min_s = 1e-6;  ///< Inter-event interval histogram: 1 us .. 10 s.
  double iei_max_s = 10.0;
  int iei_bins_per_decade = 5;
  /// A pixel is hot when its rate exceeds hot_factor times the larger of the region's median
  /// rate and one event per window (so that a mostly silent region does not call every pixel
  /// with an event hot).
  double hot_factor = 20.0;

  /// Throws noctua::Error naming the first invalid field.
  void Validate() const;
};

/// The statistics of an event stream over a region and a time window.
struct NoiseStats {
  uint64_t pixels = 0;  ///< Pixels in the region.
  double duration_s = 0.0;
  uint64_t events = 0;  ///< Events of the region inside the window.
  uint64_t on_events = 0;
  uint64_t off_events = 0;
  double mean_rate_hz = 0.0;     ///< events / (pixels * duration_s).
  double median_rate_hz = 0.0;   ///< Median over the region's pixels, silent ones included.
  double on_off_ratio = 0.0;     ///< on_events / off_events; 0 when there are no OFF events.
  double silent_fraction = 0.0;  ///< Fraction of the region's pixels without an event.
  uint64_t hot_pixels = 0;
  double hot_threshold_hz = 0.0;
  uint64_t intervals = 0;     ///< Inter-event intervals pooled over the region's pixels.
  double iei_median_s = 0.0;  ///< Their exact median; 0 without intervals.
  LogHistogram rate_hist;     ///< Per-pixel rates in Hz (silent pixels count in `below`).
  LogHistogram iei_hist;      ///< Inter-event intervals in s.
};

/// The statistics of events (sorted by time; throws noctua::Error otherwise or for an event off
/// the sensor) over the pixels where mask is non-zero (width * height, row-major; empty: every
/// pixel) and the window [t0_us, t1_us) (t1_us > t0_us).
NoiseStats ComputeNoiseStats(EventSpan events, Resolution resolution, std::span<const uint8_t> mask,
                             int64_t t0_us, int64_t t1_us, const NoiseStatsOptions& options = {});

struct QuietRegionOptions {
  int block = 10;         ///< Block side in pixels.
  double fraction = 0.1;  ///< The lowest decile of the blocks.
  /// Throws noctua::Error naming the first invalid field.
  void Validate() const;
};

struct QuietRegion {
  std::vector<uint8_t> mask;     ///< width * height, 1 on the selected blocks' pixels.
  std::vector<uint32_t> blocks;  ///< Selected blocks, as by * blocks_x + bx, increasing.
  int blocks_x = 0;
  int blocks_y = 0;
  uint64_t max_block_events = 0;     ///< Events of the busiest selected block.
  uint64_t median_block_events = 0;  ///< Median event count over all full blocks, for context.
};

/// The quiet blocks of a recording (the lowest fraction of full blocks by event count over all
/// of events); partial blocks at the right and bottom edges are never selected.
QuietRegion SelectQuietRegion(EventSpan events, Resolution resolution,
                              const QuietRegionOptions& options = {});

/// The events of a static, uniformly lit scene through the emulator, with their labels.
struct SimulatedStream {
  std::vector<Event> events;
  std::vector<sim::EventLabel> labels;
  std::vector<uint32_t> hot_pixels;  ///< The noise model's hot pixels (y * width + x).
  double shot_rate_hz = 0.0;         ///< DavisNoise::ShotRateHz(lux).
  double leak_rate_hz = 0.0;         ///< DavisNoise::LeakRateHz(lux).
};

/// Runs the emulator with params on a constant image of lux at every pixel, sampled every
/// sample_interval_s from 0 to duration_s, then flushes it. Throws noctua::Error for a bad
/// argument.
SimulatedStream SimulateStaticScene(const sim::EventEmulator::Params& params, Resolution resolution,
                                    double lux, double duration_s, double sample_interval_s,
                                    uint64_t seed);

struct RealismOptions {
  std::filesystem::path data_dir;  ///< The real-data folder.
  /// DAVIS240C recordings under data_dir.
  std::vector<std::string> recordings = DefaultRecordings();
  /// Illuminances of the simulated static scene: dark to dim, and 100 lux for the indoor
  /// recordings. Simulated in increasing order, with contrast_lux added when missing.
  std::vector<double> lux = {0.1, 1.0, 10.0, 100.0};
  /// The illuminance whose simulated scene also gets the quiet-region selection and the
  /// davis240-clean contrast.
  double contrast_lux = 1.0;
  double sim_duration_s = 20.0;
  double sample_interval_s = 0.01;
  uint64_t seed = 1;
  QuietRegionOptions quiet;
  NoiseStatsOptions stats;
  /// Reference figures (Hz per pixel) of the DND21 project (Guo and Delbruck, "Low Cost and
  /// Latency Event Camera Background Activity Denoising").
  double dnd21_shot_hz = 10.0;
  double dnd21_leak_hz = 0.2;

  static std::vector<std::string> DefaultRecordings();
  /// Throws noctua::Error naming the first invalid field.
  void Validate() const;
};

/// One row of the comparison.
struct RealismRow {
  std::string kind;    ///< "simulated", "real" or "reference".
  std::string source;  ///< Preset and illuminance, recording, or the published figure.
  std::string region;
  bool has_stats = true;  ///< False for reference rows, which carry only reference_rate_hz.
  double reference_rate_hz = 0.0;
  NoiseStats stats;
  /// Simulated rows: events of the region and window by EventSource (signal, shot, leak, hot).
  uint64_t by_source[4] = {0, 0, 0, 0};
  double model_rate_hz = 0.0;  ///< Simulated rows: ShotRateHz + LeakRateHz at the row's lux.
};

struct RealismReport {
  std::vector<RealismRow> rows;
};

/// Simulates, reads and measures every row; deterministic for a given seed.
RealismReport RunRealism(const RealismOptions& options);

/// The comparison table in Markdown (one line per row).
std::string RealismTableMarkdown(const RealismReport& report);

/// The whole report in Markdown: the command that made it, the table, the simulated events by
/// source, the inter-event interval shape, the definitions and notes on where the model stands.
std::string RealismMarkdown(const RealismReport& report, const RealismOptions& options,
                            std::string_view command);

}  // namespace noctua::eval
