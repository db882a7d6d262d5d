#pragma once
/// LC-Harris corner detection (Yasin et al.) and the eHarris reference (Vasco et al. 2016).
///
/// Both detectors keep a surface of active events per polarity and, for each event, look at the
/// window x window patch around it in which the `recent` most recently fired distinct pixels (of
/// the event's polarity) are 1 and all others 0. The event itself is always among them.
///
///   - LcHarris, score kPaperLiteral: S = sum|Ix| * sum|Iy| with Ix, Iy the horizontal and vertical
///     forward differences of the binary patch, as the paper writes it. A straight edge at about
///     45 degrees gives as large an S as a corner (both sums are large), so this score also fires
///     on diagonal edges.
///   - LcHarris, score kCorrected: the Harris response det(M) - k trace(M)^2 of the structure
///     tensor M built from the 2x2-block gradients of the binary patch (Ix = right column minus
///     left column, Iy = bottom row minus top row, each in -2..2). Every term of M is a popcount
///     of bit operations on the patch. Unlike S, M has the cross term sum(Ix Iy), which makes a
///     straight edge at any angle a rank-one tensor (a low score) and leaves two strong directions
///     only at a corner. The paper's two sums are kept as a gate: a patch with more than
///     corrected_max_transitions boundary transitions in all is scattered pixels (noise, old
///     activity), not an edge or a corner, and is rejected.
///   - EHarris: det(M) - 0.04 trace(M)^2 with Sobel 5x5 gradients (normalised to a largest
///     coefficient of 1) over the valid part of the patch and a Gaussian window (sigma 1), with the
///     parameters of Mueggler et al. 2017's evaluation of eHarris (9x9 patch, 25 events,
///     threshold 8): the reference LC-Harris is measured against.
///
/// "Most recent" is by arrival: the surface stores each pixel's arrival index, which orders pixels
/// as their timestamps do for sorted input and breaks same-microsecond ties by arrival, as the
/// per-pixel queues of the original implementations do. An event is scored only when its whole
/// window lies on the sensor and at least `recent` distinct pixels of the window have fired;
/// otherwise it is not a corner.

#include <array>
#include <cstdint>
#include <limits>
#include <optional>
#include <vector>

#include "core/types.hpp"

namespace noctua {

/// The binary patch a detector last scored: bit c of rows[r] is the pixel at (x - h + c, y - h + r)
/// with h = size / 2.
struct BinaryPatch {
  int size = 0;
  std::array<uint16_t, 16> rows{};
  [[nodiscard]] bool at(int c, int r) const {
    return ((static_cast<unsigned>(rows[static_cast<std::size_t>(r)]) >> c) & 1u) != 0;
  }
  [[nodiscard]] int count() const;
  friend bool operator==(const BinaryPatch&, const BinaryPatch&) = default;
};

/// The score a detector returns for an event it cannot score (window off the sensor, or fewer
/// than `recent` fired pixels in it), and the corrected LC-Harris score of a rejected scattered
/// patch: never a corner at any threshold.
inline constexpr double kNoCornerScore = -std::numeric_limits<double>::infinity();

/// Which score LcHarris computes on its binary patch.
enum class LcScore {
  kPaperLiteral,  ///< S = sum|Ix| * sum|Iy|, forward differences, as the paper writes it.
  kCorrected,     ///< Harris response of the 2x2-block binary structure tensor.
};

/// Builds of the LC-Harris kernel; all give identical results.
enum class LcKernelIsa {
  kFastest,   ///< The fastest the CPU runs.
  kAvx2,      ///< AVX2 + POPCNT (x86-64).
  kPortable,  ///< Compiler vector extensions on the baseline ISA.
};

/// The LC-Harris corner detector.
class LcHarris {
 public:
  /// Default thresholds (the paper gives none), chosen with the synthetic-polygon harness
  /// (tools/eval/corner_eval, 8 default scenes, seeds 1..8 and 101..108, noise 0 to 2 Hz):
  /// the literal score had its best F1 at 60..100 (about 0.3..0.45 at any threshold: it prefers
  /// diagonal edges to corners); the corrected score at -180 without noise and -120..-140 with it.
  static constexpr double kDefaultLiteralThreshold = 80.0;
  static constexpr double kDefaultCorrectedThreshold = -160.0;

  struct Params {
    /// Side of the patch in pixels (odd, 3..11; the patch is held in 128 bits); the paper's 9.
    int window = 9;
    int recent = 25;  ///< Distinct most recent pixels marked in the patch (1..window^2); paper: 25.
    LcScore score = LcScore::kPaperLiteral;
    /// A corner is an event whose score exceeds this; unset: the chosen score's default.
    std::optional<double> threshold;
    /// k of the corrected score's det - k trace^2 (0..0.25). Near 0.25 the score mostly asks for
    /// an isotropic tensor; 0.24 had the best F1 on the polygon harness, with or without noise.
    double corrected_k = 0.24;
    /// The corrected score rejects (kNoCornerScore) a patch with more horizontal plus vertical
    /// transitions than this (sum|Ix| + sum|Iy| of the paper's gradients): 25 scattered pixels
    /// have a long boundary, an edge or a corner a short one (harness: 38 for 9x9 and 25).
    int corrected_max_transitions = 38;
    bool per_polarity = true;  ///< Separate surfaces for ON and OFF events.
    /// The kernel build: the fastest the CPU runs that is no faster than this (for comparisons).
    LcKernelIsa kernel = LcKernelIsa::kFastest;
    /// Throws noctua::Error naming the first invalid field.
    void Validate() const;
    /// The threshold in use: threshold, or the chosen score's default.
    [[nodiscard]] double EffectiveThreshold() const;
  };

  /// The paper's detector with the corrected score.
  static Params CorrectedParams() {
    Params p;
    p.score = LcScore::kCorrected;
    return p;
  }

  /// The paper's detector (default Params).
  explicit LcHarris(Resolution resolution);
  LcHarris(Resolution resolution, const Params& params);

  /// Updates the surface with e and returns its score (kNoCornerScore when it has no full patch).
  double Score(const Event& e) noexcept;
  /// Updates the surface with e and says whether e is a corner.
  bool IsCorner(const Event& e) noexcept { return Score(e) > threshold_; }
  /// Appends the corner events of in to corners, in input order.
  void Process(EventSpan in, std::vector<Event>& corners);
  /// Writes the score of each event of in to scores (resized to in.size()), for threshold sweeps.
  void ScoreAll(EventSpan in, std::vector<double>& scores);
  /// Forgets every past event and zeroes the counters.
  void Reset();
  /// Renumbers the stored arrival indices densely, keeping their order. Runs by itself before the
  /// int32 arrival counter would overflow; public so that tests can check that nothing changes.
  void CompactStamps();

  /// The patch of the last event that had one (size 0 before any).
  [[nodiscard]] BinaryPatch last_patch() const;
  [[nodiscard]] const Params& params() const { return params_; }
  [[nodiscard]] double threshold() const { return threshold_; }
  [[nodiscard]] const StageCounters& counters() const { return counters_; }
  [[nodiscard]] Resolution resolution() const { return resolution_; }
  /// The kernel build in use (never kFastest).
  [[nodiscard]] LcKernelIsa kernel() const { return kernel_; }

 private:
  template <int kW, LcScore kScore>
  friend struct LcKernel;

  using ScoreFn = double (*)(LcHarris&, const Event&) noexcept;
  using BatchFn = void (*)(LcHarris&, EventSpan, std::vector<Event>*, double*);

  Resolution resolution_;
  Params params_;
  double threshold_;
  int block_shift_ = 2;  ///< Guesses are cached per (1 << block_shift_)^2 block of pixels.
  int blocks_x_ = 0;
  std::size_t plane_cells_ = 0;
  std::size_t plane_blocks_ = 0;
  int32_t next_stamp_ = 1;
  std::vector<int32_t> surface_;          ///< Arrival index per pixel and plane, 0 = never fired.
  std::vector<int32_t> guess_;            ///< Last selection threshold per block and plane.
  std::vector<int32_t> compact_scratch_;  ///< CompactStamps' buffer, reserved at construction.
  uint64_t patch_lo_ = 0;                 ///< Last patch, row-major with stride window, bits 0..63.
  uint64_t patch_hi_ = 0;                 ///< Bits 64..127.
  bool has_patch_ = false;
  LcKernelIsa kernel_ = LcKernelIsa::kPortable;
  ScoreFn score_fn_;
  BatchFn batch_fn_;
  StageCounters counters_;
};

/// The eHarris reference detector (Harris score on the same binary patch).
class EHarris {
 public:
  struct Params {
    int window = 9;            ///< Side of the patch in pixels (odd, 5..15).
    int recent = 25;           ///< Distinct most recent pixels marked in the patch (1..window^2).
    int sobel = 5;             ///< Side of the Sobel kernel (odd, 3..window).
    double sigma = 1.0;        ///< Gaussian window's standard deviation in pixels (> 0).
    double k = 0.04;           ///< Harris k.
    double threshold = 8.0;    ///< A corner is an event whose Harris score exceeds this.
    bool per_polarity = true;  ///< Separate surfaces for ON and OFF events.
    /// Throws noctua::Error naming the first invalid field.
    void Validate() const;
  };

  /// The reference with default Params.
  explicit EHarris(Resolution resolution);
  EHarris(Resolution resolution, const Params& params);

  /// Updates the surface with e and returns its Harris score (kNoCornerScore without a patch).
  double Score(const Event& e) noexcept;
  /// Updates the surface with e and says whether e is a corner.
  bool IsCorner(const Event& e) noexcept { return Score(e) > params_.threshold; }
  /// Appends the corner events of in to corners, in input order.
  void Process(EventSpan in, std::vector<Event>& corners);
  /// Writes the score of each event of in to scores (resized to in.size()).
  void ScoreAll(EventSpan in, std::vector<double>& scores);
  /// Forgets every past event and zeroes the counters.
  void Reset();

  /// The patch of the last event that had one (size 0 before any).
  [[nodiscard]] const BinaryPatch& last_patch() const { return patch_; }
  [[nodiscard]] const Params& params() const { return params_; }
  [[nodiscard]] const StageCounters& counters() const { return counters_; }
  [[nodiscard]] Resolution resolution() const { return resolution_; }

 private:
  Resolution resolution_;
  Params params_;
  int half_;
  int grad_;  ///< Side of the valid gradient region (window - sobel + 1).
  std::size_t plane_cells_ = 0;
  int64_t next_stamp_ = 1;
  std::vector<int64_t> surface_;  ///< Arrival index per pixel and plane, 0 = never fired.
  std::vector<double> sobel_x_;   ///< sobel x sobel, d/dx along the columns.
  std::vector<double> gauss_;     ///< grad x grad, sums to 1.
  std::vector<int64_t> window_;   ///< Scratch: the window's stamps.
  std::vector<int64_t> sorted_;   ///< Scratch for the selection.
  std::vector<double> image_;     ///< Scratch: the binary patch as doubles.
  BinaryPatch patch_;
  StageCounters counters_;
};

}  // namespace noctua
