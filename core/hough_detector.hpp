#pragma once
/// Object detection in a slice by a randomized Hough transform on its events in (x, y, s*t).
///
/// Each event is a point p = (x, y, s * (t - t_ref)) with t in ms, t_ref the slice's first event
/// and s the time scale (px per ms); a moving edge sweeps a plane n . p = rho whose normal gives
/// its normal flow. One search round:
///  1. Triples vote for planes: a random active event, then two more within sample_radius_px of
///     it in (x, y, s*t), drawn through a grid index (so a triple lies on one object), or two
///     random events when local_sampling is false (the literal transform). The triple's unit
///     normal (n_t >= 0) votes in a (theta, phi) accumulator, theta the normal's azimuth and phi
///     its angle from the time axis (the pole is one cell; across the equator n and -n meet).
///     Votes whose three events are still active carry over to the next round; new triples
///     replace the share that went with the removed object.
///  2. The best 3x3 (theta, phi) neighbourhood must hold min_votes votes. Its votes' mean normal
///     projects every active event to rho; the best 3-bin window of the rho histogram gives the
///     plane (of the ON and of the OFF events' histograms with polarity_planes: the plane's
///     inliers are then of that polarity in steps 2 and 3). (Voting rho per triple instead smears
///     it by the normal's error times the distance to the origin: a few degrees become tens of
///     pixels.)
///  3. Inliers (|n . p - rho| <= inlier_tol_px) are kept spatially coherent: the grid cells with
///     at least coherent_min_cell_inliers of them are split into 8-connected components and the
///     largest is kept (one object, not far-apart blobs on the same plane). The plane is refined
///     by total least squares on those inliers, and the inliers recomputed in their cells and the
///     cells around, refine_iterations times.
///  4. With grow, the object is the plane's inliers plus the 8-connected grid cells reached from
///     them that hold at least grow_min_cell_events active events (the whole outline, not only
///     the edge on the plane); otherwise it is the plane's inliers. An object below
///     min_object_events, or below min_cell_density events per occupied cell (shot noise), is
///     dropped. Its events are removed and the search repeats, up to max_objects objects,
///     max_rounds rounds, or max_dropped_in_a_row dropped planes or objects in a row.
/// With merge_fragments, two objects are merged when each is mostly of one polarity, opposite to
/// the other's, their velocities agree and they face each other across a gap along the motion: a
/// uniform shape moving along one axis fires only at its leading (ON for a bright shape) and
/// trailing (OFF) edges, two blobs apart.
///
/// Image velocity (VelocityMethod). kNormalFlow (default) samples flow_samples events of the
/// object; around each, the local edge normal comes from the time surface t(x, y) fitted to the
/// object's same-polarity events in a (2 * flow_radius_px + 1)^2 window (or, for a band thinner
/// than the window, from its spatial spread), and the normal speed from the least-squares slope
/// of the position along that normal over time, in a strip reaching flow_normal_reach_px across
/// the edge (fitting time over position instead is biased: the slice's time limits cut the band
/// at both ends, a 10-20 % speed excess). The normal flows n . v = v_n of all samples are solved
/// for v by least squares with Cauchy weights; a direction the normals do not span (one edge
/// orientation) gets no component. kPositionOverTime is the least-squares slope of the events' x
/// and y over time: unbiased, but noisy across the motion, where positions along an edge carry
/// no information. kPlaneNormal is the normal flow of the object's Hough plane: exact for one
/// straight edge, wrong for any other outline. On the detection harness (20 scenes, adaptive
/// slices of ~2500 events) the mean direction errors were 3.1, 17.7 and 55 deg, the median speed
/// errors 1.3 %, 13 % and > 100 %. A component of motion that moves less than a pixel during the
/// slice is not observable from its events: the error tail comes from such objects.
///
/// Deterministic: the random numbers are reseeded per slice from the seed and the slice's content
/// (its size and sampled events, times relative to its first), so the result does not depend on
/// earlier slices nor on the recording's time origin. Buffers are reserved up front and reused.

#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include "core/random.hpp"
#include "core/types.hpp"

namespace noctua {

/// How a detected object's image velocity is derived.
enum class VelocityMethod : uint8_t {
  kNormalFlow,        ///< Local time-surface gradients combined by robust least squares.
  kPositionOverTime,  ///< Least-squares slope of the events' positions over time.
  kPlaneNormal,       ///< Normal flow of the object's Hough plane.
};

/// One object detected in a slice.
struct Object {
  int x_min = 0;  ///< Bounding box of its events (pixels, inclusive).
  int y_min = 0;
  int x_max = 0;
  int y_max = 0;
  double cx = 0.0;  ///< Centroid of its events (px).
  double cy = 0.0;
  uint32_t event_count = 0;
  uint32_t on_events = 0;      ///< Of which ON.
  uint32_t plane_inliers = 0;  ///< Events on its refined Hough plane.
  uint32_t votes = 0;          ///< Votes in the winning accumulator neighbourhood.
  uint32_t fragments = 1;      ///< Hough objects merged into this one.
  /// Unit normal of its plane in (x, y, s*(t - t_ref)), n_t >= 0; n . p = rho on the plane.
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();
  double rho = 0.0;
  int64_t t_ref_us = 0;   ///< The slice's first event time, the plane's time origin.
  int64_t t_mean_us = 0;  ///< Mean time of its events.
  double vx_px_s = 0.0;   ///< Image velocity.
  double vy_px_s = 0.0;

  [[nodiscard]] double speed_px_s() const;
};

/// The detector's counters.
struct HoughCounters {
  StageCounters stage;  ///< events_in: slice events; events_out: events assigned to objects.
  uint64_t slices = 0;
  uint64_t rounds = 0;
  uint64_t triples = 0;             ///< Triples attempted.
  uint64_t degenerate_triples = 0;  ///< No neighbours found, or nearly collinear.
  uint64_t objects = 0;             ///< Objects reported (after merging).
  uint64_t rejected = 0;  ///< Planes or objects dropped (too few inliers, events or density).
  uint64_t merges = 0;
  uint64_t off_sensor = 0;      ///< Events outside the resolution, ignored.
  uint64_t flow_fallbacks = 0;  ///< kNormalFlow objects with too few fits (slope used).
};

/// Randomized-Hough object detector.
class HoughDetector {
 public:
  struct Params {
    Resolution resolution = kDavis240;
    /// s in (x, y, s*t): px per ms.
    double time_scale_px_per_ms = 0.5;
    /// Grid index cell size (px); also the unit of spatial coherence and growth.
    int cell_px = 4;
    /// Sample the 2nd and 3rd event of a triple near the 1st (within sample_radius_px).
    bool local_sampling = true;
    /// Radius in (x, y, s*t) within which the 2nd and 3rd events are drawn (<= 4 cells).
    double sample_radius_px = 5.0;
    /// The 2nd and 3rd events lie at least this far from the 1st.
    double min_sample_distance_px = 1.0;
    /// Triples per round: triples_per_event * active events, clamped to [min, max].
    double triples_per_event = 0.25;
    uint32_t min_triples = 200;
    uint32_t max_triples = 300;
    /// A triple votes only when sin(angle between its two edges) reaches this.
    double min_triple_sine = 0.3;
    /// Accumulator bins: theta over 360 deg, phi over [0, 90] deg.
    int theta_bins = 24;
    int phi_bins = 12;
    /// Smallest rho histogram bin (px).
    double rho_bin_px = 1.0;
    /// Votes the best neighbourhood needs for a plane.
    uint32_t min_votes = 8;
    /// Distance to the plane (px, in (x, y, s*t)) of an inlier.
    double inlier_tol_px = 1.5;
    /// A plane's inliers share one polarity (the better peak of the ON and the OFF events' rho
    /// histograms): an edge fires with the sign of its brightness step, and the leading and
    /// trailing edges of a moving shape, parallel planes a few px apart along the normal, would
    /// otherwise fall into one inlier slab and tilt its fit. Growth takes both polarities.
    bool polarity_planes = true;
    int refine_iterations = 2;
    /// Inliers a grid cell needs to be part of the plane's coherent component.
    uint32_t coherent_min_cell_inliers = 2;
    /// A plane with fewer coherent inliers is dropped (its inliers removed).
    uint32_t min_plane_inliers = 20;
    /// An object with fewer events is dropped (its events removed).
    uint32_t min_object_events = 40;
    /// An object with fewer events per grid cell it occupies is dropped: shot noise, even dense
    /// enough to link cells, stays near 1-2 events per cell; an edge fires several per pixel.
    double min_cell_density = 3.0;
    /// Grow the object from its plane over connected grid cells.
    bool grow = true;
    /// Active events a grid cell needs to be grown into.
    uint32_t grow_min_cell_events = 2;
    int max_objects = 8;
    int max_rounds = 16;
    /// The search also ends after this many rounds in a row whose plane or object was dropped
    /// (a scene whose remaining events form no object: a rotating camera's texture, noise).
    /// 3 and 4 find the same objects on the detection harness (12 scenes: 99.1 % found, 3.25 deg)
    /// and the same count on slider_depth and the hand task; 2 loses some on slider_depth.
    int max_dropped_in_a_row = 3;
    /// Merge objects with compatible velocities facing each other along their motion.
    bool merge_fragments = true;
    double merge_angle_deg = 30.0;
    /// Largest |speed difference| / larger speed.
    double merge_speed_ratio = 0.5;
    /// Largest gap along the motion between the boxes (px).
    double merge_gap_px = 40.0;
    /// Each must have at least this share of one polarity, opposite to the other's.
    double merge_polarity_purity = 0.75;
    VelocityMethod velocity = VelocityMethod::kNormalFlow;
    /// kNormalFlow: events sampled per object.
    uint32_t flow_samples = 48;
    /// kNormalFlow: half-size of the window of the local fits (px); also the strip's half-width.
    int flow_radius_px = 3;
    /// kNormalFlow: reach across the edge of the strip the normal speed is fitted in (px).
    double flow_normal_reach_px = 7.0;
    /// kNormalFlow: events a local fit needs.
    uint32_t flow_min_neighbours = 6;
    /// Seed of the per-slice random numbers.
    uint64_t seed = 1;
    /// Events per slice the buffers are reserved for (they grow beyond, once).
    std::size_t reserve_events = 16384;

    /// Throws noctua::Error naming the first invalid field.
    void Validate() const;
  };

  /// A detector with the default parameters.
  HoughDetector();
  /// Validates params (throws noctua::Error naming the field).
  explicit HoughDetector(Params params);

  /// Detects the objects of one slice (events sorted by time); clears out and appends them,
  /// largest first. Allocates only when the slice is larger than any before (or out grows).
  void Detect(EventSpan slice, std::vector<Object>& out);

  /// For each event of the last slice, the index in out of its object, or -1.
  [[nodiscard]] std::span<const int32_t> assignment() const {
    return std::span<const int32_t>(obj_of_.data(), n_);
  }
  [[nodiscard]] const Params& params() const { return params_; }
  [[nodiscard]] const HoughCounters& counters() const { return counters_; }
  void ResetCounters() { counters_ = {}; }

 private:
  struct Vote {
    uint32_t bin;
    uint32_t e1, e2, e3;
    float nx, ny, nt;
  };
  struct Plane {
    Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();
    double rho = 0.0;
    uint32_t votes = 0;
    uint32_t bin = 0;  // the accumulator cell at the centre of the winning neighbourhood
    // Its inliers' events in a grid cell c: order_[cell_start_[2c + keys[0]] .. [2c + keys[1]]),
    // one polarity's with polarity_planes, else both.
    std::array<uint32_t, 2> keys = {0, 2};
  };

  void Prepare(EventSpan slice);
  void BuildActiveList();
  bool CastVote(uint32_t i1);
  int Neighbourhood(uint32_t centre, std::array<uint32_t, 9>& cells) const;
  /// Fills region_start_ and region_cells_: each accumulator cell's 3x3 neighbourhood
  /// (Neighbourhood; a pole-centred one is the pole and row 1).
  void BuildRegions();
  [[nodiscard]] uint32_t RegionSum(uint32_t bin) const;
  /// Marks the cells of centre's neighbourhood for InRegion.
  void MarkRegion(uint32_t centre);
  /// Whether bin lies in the neighbourhood last marked.
  [[nodiscard]] bool InRegion(uint32_t bin) const { return region_mark_[bin] == region_stamp_; }
  bool FindPlane(Plane& plane);
  void CoherentInliers();
  void RefinePlane(Plane& plane);
  void Grow(int32_t label);
  void Describe(int32_t label, Object& o);
  /// The velocity of o (its events in members_, its box set) from local normal flows.
  bool NormalFlow(const Object& o, double& vx, double& vy);
  void SlopeOverTime(double& vx, double& vy) const;
  void Merge(std::vector<Object>& out);
  void Deactivate(std::span<const uint32_t> events);
  std::size_t OccupiedCells(std::span<const uint32_t> events);
  uint32_t NextStamp();
  /// The index of the sensor's grid cell (cx, cy) in the grid with its border.
  [[nodiscard]] uint32_t CellOf(int cx, int cy) const {
    return static_cast<uint32_t>((cy + 1) * pad_w_ + cx + 1);
  }
  /// Stamps the cells of events with stamp and lists each once in cells (first occurrence
  /// order; room for one more than the grid's cells); returns how many.
  std::size_t CellsOf(std::span<const uint32_t> events, uint32_t stamp, uint32_t* cells);
  /// Lists after cells[0 .. n) each of cell c's eight neighbours not stamped with stamp that
  /// holds at least min_events active events, and stamps it; returns the new count. Branch
  /// free: every neighbour is written, the count advanced by the test.
  std::size_t AddNeighbours(uint32_t c, uint32_t stamp, uint32_t min_events, uint32_t* cells,
                            std::size_t n) {
    for (const uint32_t d : around_) {
      const uint32_t nb = c + d;
      const bool join = cell_stamp_[nb] != stamp && cell_active_[nb] >= min_events;
      cell_stamp_[nb] = join ? stamp : cell_stamp_[nb];
      cells[n] = nb;
      n += join ? std::size_t{1} : std::size_t{0};
    }
    return n;
  }

  Params params_;
  HoughCounters counters_;
  SplitMix64 rng_{0};
  int grid_w_ = 0;  // the sensor's grid cells
  int grid_h_ = 0;
  int pad_w_ = 0;                     // a row of the grid with its border
  std::array<uint32_t, 8> around_{};  // offsets of a cell's eight neighbours
  // The grid cells the square of side 2 * sample_radius_px around a pixel touches: per pixel
  // column the first and last grid column, per pixel row the first and last grid row.
  std::vector<uint16_t> window_x_, window_y_;
  std::size_t n_ = 0;
  int64_t t_ref_ = 0;

  // Per event (slice order).
  std::vector<float> px_, py_, pt_;  // x, y, s * (t - t_ref) / 1000
  std::vector<uint8_t> on_;
  std::vector<uint8_t> active_;
  std::vector<uint32_t> cell_of_;
  std::vector<int32_t> obj_of_;
  std::vector<float> rho_;  // per active event (FindPlane), in active_list_'s order
  // Grid index.
  std::vector<uint32_t> cell_start_;  // offsets into order_ by key 2 * cell + polarity
  std::vector<uint32_t> order_;       // events sorted by cell
  std::vector<uint32_t> cell_active_;
  std::vector<uint32_t> cell_count_;  // scratch: Prepare's cursor per key, then inliers per cell
  std::vector<uint32_t> cell_stamp_;
  std::vector<int32_t> cell_comp_;  // component labels (CoherentInliers; 0 between calls)
  uint32_t stamp_ = 0;
  // Scratch lists.
  std::vector<uint32_t> active_buf_;          // storage of active_list_
  std::span<const uint32_t> active_list_;     // the active events: set by BuildActiveList at
                                              // each round's start, before any use
  std::vector<float> act_x_, act_y_, act_t_;  // their coordinates and polarity, in that order
  std::vector<uint8_t> act_on_;
  std::vector<Vote> votes_;
  std::vector<uint32_t> acc_;
  std::vector<uint32_t> region_start_;  // per accumulator cell, its neighbourhood's cells in
  std::vector<uint32_t> region_cells_;  // region_cells_[region_start_[b] .. region_start_[b + 1])
  std::vector<uint32_t> region_mark_;
  uint32_t region_stamp_ = 0;
  std::vector<uint32_t> rho_hist_;
  std::vector<double> rho_sum_;  // per rho bin, the sum of its events' rho
  std::vector<double> phi_cos_;  // cos of the phi bin edges, decreasing
  std::vector<uint32_t> cand_;
  std::vector<uint32_t> cand_next_;
  std::vector<uint32_t> cells_;
  std::vector<uint32_t> queue_;
  std::vector<uint32_t> members_;
  std::vector<double> flow_nx_, flow_ny_, flow_vn_;
  // kNormalFlow: the object's events sorted by polarity, row of its box and column; flow_start_
  // holds where each (polarity, row, column) or, for a sparse box, each (polarity, row) begins,
  // so that a row's events between two columns are one contiguous range of flow_points_.
  struct FlowPoint {
    float x, y, t;
  };
  std::vector<uint32_t> flow_start_;
  std::vector<uint32_t> flow_order_;  // the members sorted by column (a sparse box's first sort)
  std::vector<FlowPoint> flow_points_;
};

}  // namespace noctua
