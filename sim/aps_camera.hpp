#pragma once
/// A conventional frame camera (the DAVIS240's APS readout, global shutter) fed with the same
/// illuminance images as the event emulator: the frame-camera baseline at night.
///
/// Frame k exposes over [k / frame_rate_hz, k / frame_rate_hz + exposure_s). Between two
/// consecutive samples each pixel's illuminance varies linearly in time, so the exposure is the
/// sum of the trapezoids of the sample intervals clipped to the window (motion blur comes out
/// exactly for whatever times the samples come at). Before the first sample and after the last
/// nothing is known: a frame whose window is not covered by samples is never produced.
///
/// Photometry, per pixel, for an object far away (magnification ~ 0):
///   sensor-plane illuminance  E_s = E_equiv * T / (4 N^2)          [lux]
///   photons per second        Phi = E_s / (683 lm/W) / (h c / 555 nm) * pitch^2
///   mean electrons            mu  = QE_FF * integral(Phi dt over the exposure)
///                                   + dark_current * exposure
/// with E_equiv the rendered illuminance (lux), T the lens transmission and N the f-number; the
/// light is taken as monochromatic at 555 nm (683 lm/W, 3.58e-19 J per photon). The collected
/// charge is Poisson(mu) (shot noise of light and dark current; above mu = 64 its normal
/// approximation, mu + sqrt(mu) z rounded, z from a ziggurat), clipped to the full well; read
/// noise (normal, electrons rms) is added; the value is converted with the gain (DN per electron)
/// plus the black level, rounded and clamped to [0, 2^bits - 1].
///
/// Deterministic: every random number comes from one stream derived from the seed ("aps", a
/// SplitMix64 sequence), drawn pixel by pixel in row-major order frame after frame, so the same
/// seed gives the same frames.

#include <cstdint>
#include <span>
#include <vector>

#include "core/random.hpp"
#include "core/types.hpp"

namespace noctua::sim {

/// One frame of the camera.
struct ApsFrame {
  int64_t index = 0;       ///< k: the frame's slot in the frame clock, counted from t = 0.
  int64_t t_start_ns = 0;  ///< Start of the exposure.
  int64_t t_end_ns = 0;    ///< End of the exposure (exclusive).
  Resolution resolution;
  std::vector<uint8_t> pixels;  ///< Digital numbers, width * height, row-major.
  /// Mean over the pixels of the illuminance integrated over the exposure, E_equiv * t (lux s),
  /// before any noise.
  double mean_exposure_lux_s = 0.0;
  double mean_electrons = 0.0;  ///< Mean collected charge (after shot noise and full-well clip).
  int saturated_pixels = 0;     ///< Pixels at the full well or at the top code.
};

/// Counters of one camera.
struct ApsCounters {
  uint64_t samples = 0;
  uint64_t frames_out = 0;
  /// Frames whose window the samples covered only in part (the one under way at the first
  /// sample, the one cut off by Finish()).
  uint64_t frames_dropped = 0;
};

class ApsCamera {
 public:
  /// Defaults: a DAVIS240-like APS at night (long exposure, 8-bit output).
  struct Params {
    double frame_rate_hz = 30.0;     ///< A common video rate: assumption.
    double exposure_s = 0.02;        ///< A long night exposure within the 33 ms period: assumption.
    double f_number = 1.4;           ///< A fast lens for the 4.5 mm DAVIS240 optics: assumption.
    double lens_transmission = 0.9;  ///< Multi-coated lens: assumption.
    double pixel_pitch_m = 18.5e-6;  ///< DAVIS240 user guide.
    /// Quantum efficiency at 555 nm times fill factor: about 0.5 * 0.22 (the DAVIS240 pixel's
    /// photodiode covers about a fifth of it, no microlenses): assumption.
    double qe_fill_factor = 0.11;
    /// With read_noise_electrons, about the 55 dB of the DAVIS240 APS dynamic range; the split
    /// between the two: assumption.
    double full_well_electrons = 12000.0;
    double read_noise_electrons = 20.0;  ///< Electrons rms: assumption (see full_well_electrons).
    /// About 0.8 fA, the order of a non-pinned photodiode of this size: assumption.
    double dark_current_eps = 5000.0;
    /// The full well fills the 8-bit range above the black level (unity analogue gain):
    /// assumption.
    double gain_dn_per_electron = 0.0206;
    double black_level_dn = 8.0;  ///< A small pedestal keeps the read noise visible: assumption.
    int bits = 8;  ///< Output depth (1..8): 8-bit frames, as the datasets store them.

    /// Throws noctua::Error naming the first invalid field.
    void Validate() const;
  };

  /// Validates the parameters; the random stream derives from seed.
  ApsCamera(Resolution resolution, const Params& params, uint64_t seed);

  /// Takes the next sample: lux is width * height illuminance values (lux, finite, >= 0,
  /// row-major) at t_ns, not before the previous sample's time (an equal time is a step). Every
  /// frame whose window ends at or before t_ns is completed and queued for PopFrame. Does not
  /// allocate once the first frame has been produced and popped, as long as the caller pops every
  /// frame into the same ApsFrame.
  void AddSample(int64_t t_ns, std::span<const float> lux);
  /// Moves the oldest completed frame into out (out's pixel buffer is recycled); false if none.
  bool PopFrame(ApsFrame& out);
  /// Ends the stream: a frame whose window extends past the last sample is dropped. Frames already
  /// completed can still be popped; AddSample may not be called again.
  void Finish();

  /// Mean electrons per pixel for an E_equiv of 1 lux during 1 s (without dark current).
  [[nodiscard]] double electrons_per_lux_s() const { return electrons_per_lux_s_; }
  /// Start and end (exclusive) of frame k's exposure, in ns.
  [[nodiscard]] int64_t FrameStartNs(int64_t k) const;
  [[nodiscard]] int64_t FrameEndNs(int64_t k) const;

  [[nodiscard]] const Params& params() const { return params_; }
  [[nodiscard]] Resolution resolution() const { return resolution_; }
  [[nodiscard]] const ApsCounters& counters() const { return counters_; }

 private:
  /// Adds the integral of the linear interpolation between the last sample (at last_t_ns_) and
  /// the current one (lux at t_ns) over [a_ns, b_ns) to the accumulator.
  void Accumulate(int64_t a_ns, int64_t b_ns, int64_t t_ns, std::span<const float> lux);
  /// Turns the accumulator into frame k's digital numbers and queues it.
  void Complete(int64_t k);
  /// Sets next_frame_ to the first frame whose window starts at or after t_ns.
  void FirstFrameFrom(int64_t t_ns);

  Resolution resolution_;
  Params params_;
  SplitMix64 rng_;
  double electrons_per_lux_s_;
  int max_code_;
  bool started_ = false;
  bool finished_ = false;
  int64_t last_t_ns_ = 0;
  int64_t next_frame_ = 0;   ///< The frame under way (its window may not have started yet).
  std::vector<float> last_;  ///< The last sample's illuminance.
  std::vector<double>
      accumulator_;  ///< Integral of the illuminance over the window so far (lux s).
  /// Per pixel while a frame completes: the mean charge, and the random draws (the shot noise's
  /// normal deviate, or its Poisson count for a small mean; the read noise's deviate).
  std::vector<double> mean_;
  std::vector<double> shot_draw_;
  std::vector<double> read_draw_;
  /// Completed frames, a ring of ready_count_ frames from ready_head_; slots keep their buffers.
  std::vector<ApsFrame> ready_;
  std::size_t ready_head_ = 0;
  std::size_t ready_count_ = 0;
  ApsCounters counters_;
};

}  // namespace noctua::sim
