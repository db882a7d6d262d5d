#pragma once
/// The DAVIS-240 event emulator: illuminance images in lux, sampled at arbitrary times, in;
/// events in microseconds, sorted by time, with a ground-truth label per event, out.
///
/// Per pixel: the log intensity u = ln(E + dark_lux) goes through a first-order photoreceptor
/// low-pass filter whose cut-off frequency scales with the light, min(cutoff_max_hz * E /
/// cutoff_reference_lux, cutoff_max_hz) (an exact first-order-hold step between samples). The
/// filtered value y is interpolated linearly in time between samples; every crossing of the
/// pixel's reference level +- its threshold inside the interval becomes an event at its own
/// interpolated time (several per interval when the change spans several thresholds). The ON and
/// OFF thresholds carry a frozen per-pixel mismatch and a fresh jitter after every event. An
/// event reaches the output after a latency (plus jitter); the pixel is then blind for the
/// refractory period, at whose end its reference is reset to the filtered value of that moment.
/// Noise (DavisNoise) is merged in; the readout serialises events at readout_max_eps, delaying
/// them in bursts; any event closer than the refractory period to the pixel's previous event as
/// read out is dropped (so noise shares the pixel's dead time, and no pixel ever emits two events
/// closer than it); timestamps are truncated to 1 us.
///
/// Per sample, a vectorised pass in single precision computes every pixel's input and filtered
/// value and marks the pixels whose filtered value may reach a level (with a margin well above
/// the pass's rounding) or whose refractory period ends; only those are searched for crossings,
/// in double precision, so a sample costs a pass over the pixels plus time in proportion to its
/// events. With the low-pass filter the pixels' input and filtered values are kept in single
/// precision (relative error about 1e-7); without it the pass compares the illuminance with the
/// levels converted to lux, and the crossings use the exact double-precision logarithm.

#include <cstdint>
#include <span>
#include <string_view>
#include <vector>

#include "core/random.hpp"
#include "core/types.hpp"
#include "sim/davis_noise.hpp"

namespace noctua::sim {

/// The adaptive render rate: the next sample comes when the fastest pixel's log intensity has
/// changed by threshold_fraction of a threshold, within [min_rate_hz, max_rate_hz].
struct AdaptiveSampling {
  double threshold_fraction = 0.5;
  double min_rate_hz = 100.0;
  double max_rate_hz = 10'000.0;
  /// For a renderer that knows the scene's motion: the most an image point may move between
  /// samples (pixels); a moving edge's events are then timed to the time it takes to cross
  /// this many pixels.
  double max_flow_px = 1.0;
  /// Throws noctua::Error naming the first invalid field.
  void Validate() const;
};

/// The interval (s) to the next sample for a scene whose fastest pixel changes its log intensity
/// at max_log_rate (1/s), with the given threshold (log units):
/// threshold_fraction * threshold / max_log_rate, clamped to [1/max_rate_hz, 1/min_rate_hz].
[[nodiscard]] double NextSampleInterval(double max_log_rate, double threshold,
                                        const AdaptiveSampling& sampling);

/// The largest |ln(E1 + dark_lux) - ln(E0 + dark_lux)| / dt_s over the pixels of two images.
[[nodiscard]] double MaxLogRate(std::span<const float> lux0, std::span<const float> lux1,
                                double dt_s, double dark_lux);

/// One rendered sample: its time and the illuminance of every pixel.
struct IlluminanceSample {
  int64_t t_ns = 0;
  std::span<const float> lux;  ///< width * height, row-major, >= 0.
  /// Empty, or width * height object ids (kNoObject for the background) for the labels.
  std::span<const int32_t> object_ids = {};
};

/// Counters of one emulator: samples in, events out by source, anomalies.
struct EmulatorCounters {
  uint64_t samples = 0;
  uint64_t events_out = 0;
  uint64_t by_source[4] = {0, 0, 0, 0};  ///< Output events, indexed by EventSource.
  uint64_t refractory_dropped = 0;       ///< Events dropped for the pixel's refractory period.
  uint64_t readout_delayed = 0;          ///< Events the readout limit delayed.
  int64_t max_readout_delay_ns = 0;
  double seconds = 0.0;  ///< Processing time.
};

class EventEmulator {
 public:
  /// Defaults: the `davis240-night` preset (DESIGN.md, "DAVIS-240 sensor model").
  struct Params {
    double dark_lux = 0.1;             ///< u = ln(E + dark_lux).
    double threshold_on = 0.25;        ///< Log-intensity rise per ON event.
    double threshold_off = 0.25;       ///< Log-intensity fall per OFF event.
    double threshold_mismatch = 0.03;  ///< Sigma of the frozen per-pixel threshold offset.
    double threshold_jitter = 0.01;    ///< Sigma of the fresh offset drawn after each event.
    double min_threshold = 0.01;    ///< Floor of any pixel's threshold after mismatch and jitter.
    bool low_pass = true;           ///< The photoreceptor low-pass filter.
    double cutoff_max_hz = 3000.0;  ///< Cut-off frequency in bright light.
    double cutoff_reference_lux = 1000.0;  ///< Illuminance at which cutoff_max_hz is reached.
    double refractory_s = 0.5e-3;
    double latency_s = 15e-6;
    double latency_jitter_s = 10e-6;  ///< Sigma of a normal jitter; the latency stays >= 0.
    double readout_max_eps = 10e6;    ///< Events per second the readout passes; 0: unlimited.
    DavisNoise::Params noise;

    /// Throws noctua::Error naming the first invalid field.
    void Validate() const;
  };

  /// The preset called name: "davis240-night" (the defaults), "davis240-clean" (no shot, leak or
  /// hot-pixel noise, small mismatch) or "ideal" (no noise, mismatch, low-pass, refractory
  /// period, latency or readout limit). Throws noctua::Error for any other name.
  static Params Preset(std::string_view name);

  /// Draws the frozen per-pixel thresholds; the random streams derive from seed.
  EventEmulator(Resolution resolution, const Params& params, uint64_t seed);

  /// Takes the next sample (times strictly increasing) and appends to events the events that are
  /// final: those before the sample's time (later ones wait for the next call or Flush). labels,
  /// when given, receives one label per event. The first sample only sets the pixels' state.
  void Process(const IlluminanceSample& sample, std::vector<Event>& events,
               std::vector<EventLabel>* labels = nullptr);
  /// Process with the time in seconds (rounded to the nearest nanosecond).
  void Process(double t_s, std::span<const float> lux, std::vector<Event>& events,
               std::vector<EventLabel>* labels = nullptr, std::span<const int32_t> object_ids = {});
  /// Appends every event still held back (latency, readout) at the end of a run.
  void Flush(std::vector<Event>& events, std::vector<EventLabel>* labels = nullptr);

  /// The largest per-pixel change rate of the input log intensity between the last two samples.
  [[nodiscard]] double last_max_log_rate() const { return last_max_log_rate_; }
  /// The largest change of the input log intensity between the last two samples over the pixels
  /// whose change stayed below the smaller threshold (log units): a bigger change is a moving
  /// edge that jumped across the pixel, which sampling faster would not make smaller. (The
  /// low-pass filter's own relaxation needs no samples: its step is exact for an input that is
  /// linear between them.)
  [[nodiscard]] double last_smooth_change() const { return last_smooth_change_; }
  /// NextSampleInterval for the last two samples and the smaller nominal threshold.
  [[nodiscard]] double NextSampleInterval(const AdaptiveSampling& sampling) const;

  [[nodiscard]] const Params& params() const { return params_; }
  [[nodiscard]] Resolution resolution() const { return resolution_; }
  [[nodiscard]] const EmulatorCounters& counters() const { return counters_; }
  [[nodiscard]] const DavisNoise& noise() const { return noise_; }
  /// The frozen ON and OFF thresholds of each pixel (before per-event jitter).
  [[nodiscard]] std::span<const float> thresholds_on() const { return c_on_; }
  [[nodiscard]] std::span<const float> thresholds_off() const { return c_off_; }

 private:
  static constexpr int64_t kNever = INT64_MIN;

  /// The per-pixel state that only pixels with events touch, kept together.
  struct Pixel {
    double ref = 0.0;      ///< Reference level.
    float next_on = 0.0f;  ///< Thresholds of the next event (with jitter).
    float next_off = 0.0f;
    int64_t refractory_end_ns = kNever;  ///< End of a pending refractory period, or kNever.
    int64_t last_out_ns = kNever;        ///< Time of the pixel's last output event, or kNever.
  };

  /// A pixel the single-precision pass flagged, with its filtered value at the interval's ends.
  struct Flagged {
    uint32_t pixel = 0;
    double y0 = 0.0;
    double y1 = 0.0;
  };

  void Signal(int64_t t0_ns, int64_t t1_ns, std::span<const float> lux,
              std::span<const int32_t> ids);
  /// The crossings of pixel i over [t0_ns, t1_ns), its filtered value going from y0 to y1, in
  /// double precision.
  void ExactPixel(uint32_t i, int64_t t0_ns, int64_t t1_ns, double y0, double y1,
                  std::span<const int32_t> ids);
  /// Sets the single-precision bounds of pixel i from its reference and next thresholds.
  void SetBounds(uint32_t i);
  void Emit(int64_t before_ns, std::vector<Event>& events, std::vector<EventLabel>* labels);
  /// Sorts pending_ from pending_sorted_ on and merges it into the sorted part.
  void SortPending();
  double NextThreshold(float frozen);
  int64_t Latency();

  Resolution resolution_;
  Params params_;
  DavisNoise noise_;
  Rng jitter_rng_;
  Rng latency_rng_;
  int64_t refractory_ns_;
  int64_t readout_service_ns_;  ///< 0: unlimited.
  bool fast_log_;               ///< The single-precision log applies (dark_lux is a normal float).
  bool started_ = false;
  int64_t last_t_ns_ = 0;
  double last_max_log_rate_ = 0.0;
  double last_smooth_change_ = 0.0;
  // Per-pixel state, structure of arrays for the pass over all pixels.
  std::vector<float> c_on_, c_off_;  ///< Frozen thresholds.
  std::vector<float> lux_;           ///< Illuminance at the last sample.
  std::vector<float> lux_next_;      ///< The current sample's, while it is processed.
  std::vector<float> u_;             ///< Input log intensity at the last sample (low-pass only).
  std::vector<float> d_;  ///< Filtered minus input log intensity at the last sample (low-pass).
  /// At or above hi_ or at or below lo_ the pixel needs the exact update: levels less a margin,
  /// in log units with the low-pass filter and in lux without; hi_ = -infinity when its
  /// refractory period ends in the current interval, hi_ = +infinity and lo_ = -infinity while it
  /// lasts.
  std::vector<float> hi_, lo_;
  std::vector<Pixel> pixel_;
  std::vector<int32_t> ids_;             ///< Object ids at the last sample.
  std::vector<uint32_t> in_refractory_;  ///< The pixels with a pending refractory period.
  std::vector<Flagged> flagged_;         ///< The current interval's flagged pixels.
  std::vector<SensorEvent> pending_;     ///< Events not yet final; sorted up to pending_sorted_.
  std::size_t pending_sorted_ = 0;
  std::vector<SensorEvent> scratch_;  ///< For sorting and merging pending_.
  std::vector<uint32_t> radix_counts_;
  int64_t readout_free_ns_ = kNever;  ///< When the readout can pass its next event.
  EmulatorCounters counters_;
};

}  // namespace noctua::sim
