#include "core/hough_detector.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numbers>

#include "core/check.hpp"
#include "core/timing.hpp"

namespace noctua {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr uint32_t kMaxRhoBins = 2048;
constexpr int kNeighbourTries = 6;
constexpr int kMaxSampleCells = 4;
constexpr int kMaxObjects = 64;
constexpr uint32_t kNoCell = std::numeric_limits<uint32_t>::max();
/// Smallest eigenvalue ratio of the normals' scatter for both velocity components to be solved.
constexpr double kFlowRankCutoff = 0.03;
constexpr int kFlowIterations = 6;
// kNormalFlow indexes an object's events by pixel while its box (both polarities) holds at most
// this many keys per event plus the base, else by row.
constexpr std::size_t kFlowPixelIndexPerEvent = 8;
constexpr std::size_t kFlowPixelIndexBase = 4096;

}  // namespace

double Object::speed_px_s() const { return std::hypot(vx_px_s, vy_px_s); }

void HoughDetector::Params::Validate() const {
  const auto& p = *this;
  NOCTUA_THROW_UNLESS(
      p.resolution.valid() && p.resolution.width <= 65536 && p.resolution.height <= 65536,
      "HoughDetector::Params.resolution = " << p.resolution.ToString()
                                            << ": expected 1..65536 on each side");
  NOCTUA_THROW_UNLESS(std::isfinite(p.time_scale_px_per_ms) && p.time_scale_px_per_ms > 0.0,
                      "HoughDetector::Params.time_scale_px_per_ms = "
                          << p.time_scale_px_per_ms << ": expected a finite value > 0");
  NOCTUA_THROW_UNLESS(p.cell_px >= 1 && p.cell_px <= 64,
                      "HoughDetector::Params.cell_px = " << p.cell_px << ": expected in [1, 64]");
  // The grid with its border is indexed in 32 bits, twice per cell (by polarity).
  const uint64_t grid_cells =
      static_cast<uint64_t>((p.resolution.width + p.cell_px - 1) / p.cell_px + 2) *
      static_cast<uint64_t>((p.resolution.height + p.cell_px - 1) / p.cell_px + 2);
  NOCTUA_THROW_UNLESS(grid_cells <= (uint64_t{1} << 28),
                      "HoughDetector::Params.cell_px = "
                          << p.cell_px << ": a grid of " << grid_cells << " cells on "
                          << p.resolution.ToString() << ", expected at most 2^28 (larger cells)");
  NOCTUA_THROW_UNLESS(p.sample_radius_px > 0.0 && p.sample_radius_px <= kMaxSampleCells * p.cell_px,
                      "HoughDetector::Params.sample_radius_px = "
                          << p.sample_radius_px << ": expected in (0, " << kMaxSampleCells
                          << " * cell_px = " << kMaxSampleCells * p.cell_px << "]");
  NOCTUA_THROW_UNLESS(
      p.min_sample_distance_px >= 0.0 && p.min_sample_distance_px < p.sample_radius_px,
      "HoughDetector::Params.min_sample_distance_px = " << p.min_sample_distance_px
                                                        << ": expected in [0, sample_radius_px)");
  NOCTUA_THROW_UNLESS(
      p.triples_per_event > 0.0 && std::isfinite(p.triples_per_event),
      "HoughDetector::Params.triples_per_event = " << p.triples_per_event << ": expected > 0");
  NOCTUA_THROW_UNLESS(p.min_triples >= 1,
                      "HoughDetector::Params.min_triples = " << p.min_triples << ": expected >= 1");
  NOCTUA_THROW_UNLESS(p.max_triples >= p.min_triples && p.max_triples <= 1000000,
                      "HoughDetector::Params.max_triples = "
                          << p.max_triples << ": expected in [min_triples, 1000000]");
  NOCTUA_THROW_UNLESS(
      p.min_triple_sine >= 0.0 && p.min_triple_sine < 1.0,
      "HoughDetector::Params.min_triple_sine = " << p.min_triple_sine << ": expected in [0, 1)");
  NOCTUA_THROW_UNLESS(
      p.theta_bins >= 8 && p.theta_bins <= 720 && p.theta_bins % 2 == 0,
      "HoughDetector::Params.theta_bins = " << p.theta_bins << ": expected even, in [8, 720]");
  NOCTUA_THROW_UNLESS(
      p.phi_bins >= 3 && p.phi_bins <= 360,
      "HoughDetector::Params.phi_bins = " << p.phi_bins << ": expected in [3, 360]");
  NOCTUA_THROW_UNLESS(p.rho_bin_px > 0.0 && std::isfinite(p.rho_bin_px),
                      "HoughDetector::Params.rho_bin_px = " << p.rho_bin_px << ": expected > 0");
  NOCTUA_THROW_UNLESS(p.min_votes >= 1,
                      "HoughDetector::Params.min_votes = " << p.min_votes << ": expected >= 1");
  NOCTUA_THROW_UNLESS(
      p.inlier_tol_px > 0.0 && std::isfinite(p.inlier_tol_px),
      "HoughDetector::Params.inlier_tol_px = " << p.inlier_tol_px << ": expected > 0");
  NOCTUA_THROW_UNLESS(p.refine_iterations >= 0 && p.refine_iterations <= 20,
                      "HoughDetector::Params.refine_iterations = " << p.refine_iterations
                                                                   << ": expected in [0, 20]");
  NOCTUA_THROW_UNLESS(p.min_plane_inliers >= 3, "HoughDetector::Params.min_plane_inliers = "
                                                    << p.min_plane_inliers << ": expected >= 3");
  NOCTUA_THROW_UNLESS(p.min_object_events >= 3, "HoughDetector::Params.min_object_events = "
                                                    << p.min_object_events << ": expected >= 3");
  NOCTUA_THROW_UNLESS(p.coherent_min_cell_inliers >= 1,
                      "HoughDetector::Params.coherent_min_cell_inliers = "
                          << p.coherent_min_cell_inliers << ": expected >= 1");
  NOCTUA_THROW_UNLESS(p.min_cell_density >= 0.0 && std::isfinite(p.min_cell_density),
                      "HoughDetector::Params.min_cell_density = " << p.min_cell_density
                                                                  << ": expected finite and >= 0");
  NOCTUA_THROW_UNLESS(p.grow_min_cell_events >= 1,
                      "HoughDetector::Params.grow_min_cell_events = " << p.grow_min_cell_events
                                                                      << ": expected >= 1");
  NOCTUA_THROW_UNLESS(p.max_objects >= 1 && p.max_objects <= kMaxObjects,
                      "HoughDetector::Params.max_objects = "
                          << p.max_objects << ": expected in [1, " << kMaxObjects << "]");
  NOCTUA_THROW_UNLESS(
      p.max_rounds >= 1 && p.max_rounds <= 1024,
      "HoughDetector::Params.max_rounds = " << p.max_rounds << ": expected in [1, 1024]");
  NOCTUA_THROW_UNLESS(p.max_dropped_in_a_row >= 1 && p.max_dropped_in_a_row <= 1024,
                      "HoughDetector::Params.max_dropped_in_a_row = " << p.max_dropped_in_a_row
                                                                      << ": expected in [1, 1024]");
  NOCTUA_THROW_UNLESS(
      p.merge_angle_deg >= 0.0 && p.merge_angle_deg <= 180.0,
      "HoughDetector::Params.merge_angle_deg = " << p.merge_angle_deg << ": expected in [0, 180]");
  NOCTUA_THROW_UNLESS(p.merge_speed_ratio >= 0.0 && p.merge_speed_ratio <= 1.0,
                      "HoughDetector::Params.merge_speed_ratio = " << p.merge_speed_ratio
                                                                   << ": expected in [0, 1]");
  NOCTUA_THROW_UNLESS(p.merge_polarity_purity > 0.5 && p.merge_polarity_purity <= 1.0,
                      "HoughDetector::Params.merge_polarity_purity = " << p.merge_polarity_purity
                                                                       << ": expected in (0.5, 1]");
  NOCTUA_THROW_UNLESS(
      p.merge_gap_px >= 0.0 && std::isfinite(p.merge_gap_px),
      "HoughDetector::Params.merge_gap_px = " << p.merge_gap_px << ": expected finite and >= 0");
  NOCTUA_THROW_UNLESS(
      p.flow_samples >= 3 && p.flow_samples <= 100000,
      "HoughDetector::Params.flow_samples = " << p.flow_samples << ": expected in [3, 100000]");
  NOCTUA_THROW_UNLESS(
      p.flow_radius_px >= 1 && p.flow_radius_px <= 16,
      "HoughDetector::Params.flow_radius_px = " << p.flow_radius_px << ": expected in [1, 16]");
  NOCTUA_THROW_UNLESS(p.flow_normal_reach_px >= 1.0 && p.flow_normal_reach_px <= 64.0,
                      "HoughDetector::Params.flow_normal_reach_px = " << p.flow_normal_reach_px
                                                                      << ": expected in [1, 64]");
  NOCTUA_THROW_UNLESS(
      p.flow_min_neighbours >= 3,
      "HoughDetector::Params.flow_min_neighbours = " << p.flow_min_neighbours << ": expected >= 3");
}

HoughDetector::HoughDetector() : HoughDetector(Params{}) {}

HoughDetector::HoughDetector(Params params) : params_(params) {
  params_.Validate();
  grid_w_ = (params_.resolution.width + params_.cell_px - 1) / params_.cell_px;
  grid_h_ = (params_.resolution.height + params_.cell_px - 1) / params_.cell_px;
  // Per pixel column (row), the first and last grid column (row) within sample_radius_px.
  const int reach = static_cast<int>(std::floor(params_.sample_radius_px));
  for (int x = 0; x < params_.resolution.width; ++x) {
    window_x_.push_back(static_cast<uint16_t>(std::max(0, x - reach) / params_.cell_px));
    window_x_.push_back(
        static_cast<uint16_t>(std::min(grid_w_ - 1, (x + reach) / params_.cell_px)));
  }
  for (int y = 0; y < params_.resolution.height; ++y) {
    window_y_.push_back(static_cast<uint16_t>(std::max(0, y - reach) / params_.cell_px));
    window_y_.push_back(
        static_cast<uint16_t>(std::min(grid_h_ - 1, (y + reach) / params_.cell_px)));
  }
  // The grid has a border of one empty cell all round: every cell of the sensor has its eight
  // neighbours, so the searches over cells need no bounds.
  pad_w_ = grid_w_ + 2;
  const auto w = static_cast<uint32_t>(pad_w_);
  around_ = {0u - w - 1u, 0u - w, 0u - w + 1u, 0u - 1u, 1u, w - 1u, w, w + 1u};
  const auto cells = static_cast<std::size_t>(pad_w_) * static_cast<std::size_t>(grid_h_ + 2);
  const std::size_t n = params_.reserve_events;
  for (auto* v : {&px_, &py_, &pt_, &rho_, &act_x_, &act_y_, &act_t_}) v->reserve(n);
  act_on_.reserve(n);
  on_.reserve(n);
  active_.reserve(n);
  cell_of_.reserve(n);
  obj_of_.reserve(n);
  order_.reserve(n);
  active_buf_.resize(n);
  cand_.reserve(n);
  cand_next_.reserve(n);
  members_.reserve(n);
  cell_start_.assign(2 * cells + 1, 0);
  cell_active_.assign(cells, 0);
  cell_count_.assign(2 * cells, 0);
  cell_stamp_.assign(cells, 0);
  cell_comp_.assign(cells, 0);
  cells_.assign(cells + 1, 0);
  queue_.assign(cells + 1, 0);
  // Carried-over votes plus new ones stay within max(the last round's, max_triples + 1): see
  // FindPlane; the reserve leaves a round's worth more.
  votes_.reserve(static_cast<std::size_t>(params_.max_triples) +
                 static_cast<std::size_t>(params_.max_rounds) + 1);
  acc_.assign(
      static_cast<std::size_t>(params_.theta_bins) * static_cast<std::size_t>(params_.phi_bins), 0);
  rho_hist_.assign(2 * kMaxRhoBins, 0);
  rho_sum_.assign(2 * kMaxRhoBins, 0.0);
  for (int k = 1; k < params_.phi_bins; ++k) {
    phi_cos_.push_back(std::cos(0.5 * kPi * k / params_.phi_bins));
  }
  BuildRegions();
  flow_nx_.reserve(params_.flow_samples);
  flow_ny_.reserve(params_.flow_samples);
  flow_vn_.reserve(params_.flow_samples);
  flow_start_.reserve(std::max(
      kFlowPixelIndexPerEvent * n + kFlowPixelIndexBase + 1,
      2 * static_cast<std::size_t>(params_.resolution.width + params_.resolution.height) + 1));
  flow_order_.reserve(n);
  flow_points_.reserve(n);
}

uint32_t HoughDetector::NextStamp() {
  if (++stamp_ == 0) {
    std::fill(cell_stamp_.begin(), cell_stamp_.end(), 0u);
    stamp_ = 1;
  }
  return stamp_;
}

void HoughDetector::Prepare(EventSpan slice) {
  n_ = slice.size();
  for (auto* v : {&px_, &py_, &pt_}) v->resize(n_);
  on_.resize(n_);
  active_.resize(n_);
  cell_of_.resize(n_);
  obj_of_.assign(n_, -1);
  // The per-round lists (a slice larger than any before grows them once).
  if (active_buf_.size() < n_) active_buf_.resize(n_);
  for (auto* v : {&act_x_, &act_y_, &act_t_, &rho_}) {
    if (v->size() < n_) v->resize(n_);
  }
  if (act_on_.size() < n_) act_on_.resize(n_);
  active_list_ = {};  // the first round lists the active events from all of them
  t_ref_ = n_ > 0 ? slice.front().t : 0;
  const double s_per_us = params_.time_scale_px_per_ms / 1000.0;
  const int cell = params_.cell_px;
  std::fill(cell_start_.begin(), cell_start_.end(), 0u);
  std::size_t valid = 0;
  for (std::size_t i = 0; i < n_; ++i) {
    const Event& e = slice[i];
    px_[i] = static_cast<float>(e.x);
    py_[i] = static_cast<float>(e.y);
    pt_[i] =
        static_cast<float>(s_per_us * (static_cast<double>(e.t) - static_cast<double>(t_ref_)));
    on_[i] = e.on ? 1 : 0;
    if (e.x < params_.resolution.width && e.y < params_.resolution.height) {
      const uint32_t c = CellOf(e.x / cell, e.y / cell);
      cell_of_[i] = c;
      ++cell_start_[2 * c + on_[i] + 1];
      active_[i] = 1;
      ++valid;
    } else {
      cell_of_[i] = kNoCell;
      active_[i] = 0;
      ++counters_.off_sensor;
    }
  }
  const std::size_t cells = cell_active_.size();
  for (std::size_t c = 0; c < cells; ++c) {
    cell_active_[c] = cell_start_[2 * c + 1] + cell_start_[2 * c + 2];
  }
  for (std::size_t k = 0; k < 2 * cells; ++k) {
    cell_start_[k + 1] += cell_start_[k];
    cell_count_[k] = cell_start_[k];
  }
  order_.resize(valid);
  for (std::size_t i = 0; i < n_; ++i) {
    if (cell_of_[i] != kNoCell) {
      order_[cell_count_[2 * cell_of_[i] + on_[i]]++] = static_cast<uint32_t>(i);
    }
  }
}

void HoughDetector::BuildActiveList() {
  // The active events' coordinates and polarity go beside their indices, so the passes over
  // them read contiguous memory. The slice's first round lists them from all events, later
  // ones compact the last list in place (events only ever leave it). Every entry is written and
  // the end advanced by its flag: after the first rounds, which events are still active follows
  // no pattern a branch predictor could learn.
  uint32_t* const out = active_buf_.data();
  float* const ax = act_x_.data();
  float* const ay = act_y_.data();
  float* const at = act_t_.data();
  uint8_t* const aon = act_on_.data();
  std::size_t k = 0;
  if (active_list_.empty() || active_list_.data() != out) {
    for (std::size_t i = 0; i < n_; ++i) {
      out[k] = static_cast<uint32_t>(i);
      ax[k] = px_[i];
      ay[k] = py_[i];
      at[k] = pt_[i];
      aon[k] = on_[i];
      k += active_[i] != 0 ? std::size_t{1} : std::size_t{0};
    }
  } else {
    const std::size_t last = active_list_.size();
    for (std::size_t j = 0; j < last; ++j) {
      const uint32_t i = out[j];
      out[k] = i;
      ax[k] = ax[j];
      ay[k] = ay[j];
      at[k] = at[j];
      aon[k] = aon[j];
      k += active_[i] != 0 ? std::size_t{1} : std::size_t{0};
    }
  }
  active_list_ = std::span<const uint32_t>(out, k);
}

std::size_t HoughDetector::OccupiedCells(std::span<const uint32_t> events) {
  return CellsOf(events, NextStamp(), cells_.data());
}

void HoughDetector::Deactivate(std::span<const uint32_t> events) {
  for (const uint32_t i : events) {
    if (active_[i] == 0) continue;
    active_[i] = 0;
    --cell_active_[cell_of_[i]];
  }
}

bool HoughDetector::CastVote(uint32_t i1) {
  uint32_t i2 = 0;
  uint32_t i3 = 0;
  const double r2 = params_.sample_radius_px * params_.sample_radius_px;
  const double min2 = params_.min_sample_distance_px * params_.min_sample_distance_px;
  auto dist2 = [&](uint32_t a, uint32_t b) {
    const double dx = px_[a] - px_[b];
    const double dy = py_[a] - py_[b];
    const double dt = pt_[a] - pt_[b];
    return dx * dx + dy * dy + dt * dt;
  };
  if (params_.local_sampling) {
    // The grid cells that the square of side 2 * sample_radius_px around the first event
    // touches (3 or 4 cells a side at the defaults, not the 5 of the cells' own neighbourhood,
    // which would draw outside the sampling ball more often). The events of a row's cells are
    // contiguous in order_, so the r-th event of the window is found from the rows' counts alone
    // (the draws reject the inactive ones).
    constexpr int kSide = 2 * kMaxSampleCells + 1;
    std::array<uint32_t, kSide + 1> row_cum;
    std::array<uint32_t, kSide> row_first;
    const auto ex = static_cast<std::size_t>(px_[i1]);
    const auto ey = static_cast<std::size_t>(py_[i1]);
    const int x0 = window_x_[2 * ex];
    const int x1 = window_x_[2 * ex + 1];
    const int y0 = window_y_[2 * ey];
    const int y1 = window_y_[2 * ey + 1];
    const auto rows = static_cast<std::size_t>(y1 - y0 + 1);
    row_cum[0] = 0;
    for (std::size_t k = 0; k < rows; ++k) {
      const int y = y0 + static_cast<int>(k);
      row_first[k] = cell_start_[2 * CellOf(x0, y)];
      row_cum[k + 1] = row_cum[k] + cell_start_[2 * CellOf(x1, y) + 2] - row_first[k];
    }
    const uint32_t total = row_cum[rows];
    if (total < 3) return false;
    auto locate = [&](uint32_t r) {
      std::size_t k = 0;
      while (row_cum[k + 1] <= r) ++k;
      return order_[row_first[k] + (r - row_cum[k])];
    };
    auto pick = [&](uint32_t exclude, uint32_t& out) {
      for (int attempt = 0; attempt < kNeighbourTries; ++attempt) {
        const uint32_t idx = locate(static_cast<uint32_t>(rng_.Below(total)));
        if (idx == i1 || idx == exclude || active_[idx] == 0) continue;
        const double d2 = dist2(idx, i1);
        if (d2 > r2 || d2 < min2) continue;
        out = idx;
        return true;
      }
      return false;
    };
    if (!pick(i1, i2) || !pick(i2, i3)) return false;
  } else {
    const std::size_t na = active_list_.size();
    i2 = active_list_[rng_.Below(na)];
    i3 = active_list_[rng_.Below(na)];
    if (i2 == i1 || i3 == i1 || i2 == i3) return false;
    if (dist2(i2, i1) < min2 || dist2(i3, i1) < min2) return false;
  }
  const Eigen::Vector3d p1(px_[i1], py_[i1], pt_[i1]);
  const Eigen::Vector3d a = Eigen::Vector3d(px_[i2], py_[i2], pt_[i2]) - p1;
  const Eigen::Vector3d b = Eigen::Vector3d(px_[i3], py_[i3], pt_[i3]) - p1;
  Eigen::Vector3d n = a.cross(b);
  const double sine2 = params_.min_triple_sine * params_.min_triple_sine;
  const double nn = n.squaredNorm();
  if (nn <= sine2 * a.squaredNorm() * b.squaredNorm() || nn == 0.0) return false;
  n /= std::sqrt(nn);
  if (n.z() < 0.0) n = -n;
  const auto tb_count = static_cast<uint32_t>(params_.theta_bins);
  const auto pb_count = static_cast<uint32_t>(params_.phi_bins);
  // phi = acos(n_t) grows as n_t falls: the bin is the number of bin edges cos(k * dphi) above.
  uint32_t pb = 0;
  while (pb + 1 < pb_count && n.z() < phi_cos_[pb]) ++pb;
  uint32_t tb = 0;
  if (pb > 0) {
    const double theta = std::atan2(n.y(), n.x()) + kPi;
    tb = std::min(static_cast<uint32_t>(theta / (2.0 * kPi) * tb_count), tb_count - 1);
  }
  const uint32_t bin = pb * tb_count + tb;
  ++acc_[bin];
  votes_.push_back({bin, i1, i2, i3, static_cast<float>(n.x()), static_cast<float>(n.y()),
                    static_cast<float>(n.z())});
  return true;
}

int HoughDetector::Neighbourhood(uint32_t centre, std::array<uint32_t, 9>& cells) const {
  // Row 0 is the pole, a single cell (theta undefined) that neighbours every cell of row 1;
  // across the equator (the last row), a plane's normal n is the same as -n: theta + 180 deg.
  const auto tb_count = static_cast<uint32_t>(params_.theta_bins);
  const auto pb_count = static_cast<uint32_t>(params_.phi_bins);
  const uint32_t pc = centre / tb_count;
  const uint32_t tc = centre % tb_count;
  int n = 0;
  auto row = [&](uint32_t p, uint32_t t) {
    for (uint32_t d = 0; d < 3; ++d)
      cells[static_cast<std::size_t>(n++)] = p * tb_count + (t + tb_count + d - 1) % tb_count;
  };
  if (pc == 0) {
    cells[static_cast<std::size_t>(n++)] = 0;
    return n;  // the caller adds row 1
  }
  if (pc == 1) {
    cells[static_cast<std::size_t>(n++)] = 0;
  } else {
    row(pc - 1, tc);
  }
  row(pc, tc);
  if (pc + 1 < pb_count) {
    row(pc + 1, tc);
  } else {
    row(pc, (tc + tb_count / 2) % tb_count);
  }
  return n;
}

void HoughDetector::BuildRegions() {
  // A pole-centred region is the pole and all of row 1.
  const auto tb_count = static_cast<uint32_t>(params_.theta_bins);
  const auto bins = static_cast<uint32_t>(acc_.size());
  region_start_.assign(bins + 1, 0);
  region_cells_.clear();
  for (uint32_t b = 0; b < bins; ++b) {
    std::array<uint32_t, 9> cells{};
    const int n = Neighbourhood(b, cells);
    region_cells_.insert(region_cells_.end(), cells.begin(), cells.begin() + n);
    if (b / tb_count == 0) {
      for (uint32_t t = 0; t < tb_count; ++t) region_cells_.push_back(tb_count + t);
    }
    region_start_[b + 1] = static_cast<uint32_t>(region_cells_.size());
  }
  region_mark_.assign(bins, 0);
}

uint32_t HoughDetector::RegionSum(uint32_t bin) const {
  uint32_t sum = 0;
  for (uint32_t k = region_start_[bin]; k < region_start_[bin + 1]; ++k) {
    sum += acc_[region_cells_[k]];
  }
  return sum;
}

void HoughDetector::MarkRegion(uint32_t centre) {
  if (++region_stamp_ == 0) {
    std::fill(region_mark_.begin(), region_mark_.end(), 0u);
    region_stamp_ = 1;
  }
  for (uint32_t k = region_start_[centre]; k < region_start_[centre + 1]; ++k) {
    region_mark_[region_cells_[k]] = region_stamp_;
  }
}

bool HoughDetector::FindPlane(Plane& plane) {
  BuildActiveList();
  const std::size_t na = active_list_.size();
  if (na < std::max<std::size_t>(3, params_.min_plane_inliers)) return false;
  const auto wanted =
      static_cast<uint32_t>(std::min(params_.triples_per_event * static_cast<double>(na), 1e9));
  const uint32_t triples = std::clamp(wanted, params_.min_triples, params_.max_triples);
  // Votes of earlier rounds whose three events are all still active stand (those of removed
  // objects go); new triples top them up.
  std::fill(acc_.begin(), acc_.end(), 0u);
  const std::size_t before = votes_.size();
  std::size_t kept = 0;
  for (const Vote& v : votes_) {
    if (active_[v.e1] == 0 || active_[v.e2] == 0 || active_[v.e3] == 0) continue;
    votes_[kept++] = v;
    ++acc_[v.bin];
  }
  votes_.resize(kept);
  // Replace the share of the attempts whose votes went.
  const uint32_t attempts =
      before == 0 ? triples
                  : static_cast<uint32_t>(std::ceil(
                        triples * (1.0 - static_cast<double>(kept) / static_cast<double>(before))));
  for (uint32_t k = 0; k < attempts; ++k) {
    const uint32_t i1 = active_list_[rng_.Below(na)];
    if (!CastVote(i1)) ++counters_.degenerate_triples;
  }
  counters_.triples += attempts;

  uint32_t best = 0;
  uint32_t best_sum = 0;
  for (uint32_t b = 0; b < acc_.size(); ++b) {
    if (acc_[b] == 0) continue;
    const uint32_t s = RegionSum(b);
    if (s > best_sum) {
      best_sum = s;
      best = b;
    }
  }
  if (best_sum < params_.min_votes) return false;

  // Mean normal of the neighbourhood's votes (signs aligned with the best cell's centre, which
  // matters across the equator), then of the votes within 12 deg of it.
  const auto tb_count = static_cast<uint32_t>(params_.theta_bins);
  const double phi_c = (best / tb_count + 0.5) * 0.5 * kPi / params_.phi_bins;
  const double theta_c = (best % tb_count + 0.5) * 2.0 * kPi / params_.theta_bins - kPi;
  const Eigen::Vector3d centre(std::sin(phi_c) * std::cos(theta_c),
                               std::sin(phi_c) * std::sin(theta_c), std::cos(phi_c));
  Eigen::Vector3d m = Eigen::Vector3d::Zero();
  MarkRegion(best);
  for (const auto& v : votes_) {
    if (!InRegion(v.bin)) continue;
    const Eigen::Vector3d n(v.nx, v.ny, v.nt);
    m += n.dot(centre) >= 0.0 ? n : Eigen::Vector3d(-n);
  }
  if (m.squaredNorm() == 0.0) return false;
  m.normalize();
  const double cos_tol = std::cos(12.0 * kPi / 180.0);
  Eigen::Vector3d m2 = Eigen::Vector3d::Zero();
  uint32_t close = 0;
  for (const auto& v : votes_) {
    const Eigen::Vector3d n(v.nx, v.ny, v.nt);
    const double c = n.dot(m);
    if (std::abs(c) >= cos_tol) {
      m2 += c >= 0.0 ? n : Eigen::Vector3d(-n);
      ++close;
    }
  }
  if (close >= 3 && m2.squaredNorm() > 0.0) m = m2.normalized();
  if (m.z() < 0.0) m = -m;

  // rho histogram of the active events along the normal (one per polarity with
  // polarity_planes), with each bin's sum of rho; the best 3-bin window. rho_ is indexed as
  // active_list_.
  const std::size_t na_all = active_list_.size();
  const float* const ax = act_x_.data();
  const float* const ay = act_y_.data();
  const float* const at = act_t_.data();
  const uint8_t* const aon = act_on_.data();
  float* const rho_of = rho_.data();
  float lo = std::numeric_limits<float>::max();
  float hi = std::numeric_limits<float>::lowest();
  for (std::size_t k = 0; k < na_all; ++k) {
    const auto r = static_cast<float>(m.x() * ax[k] + m.y() * ay[k] + m.z() * at[k]);
    rho_of[k] = r;
    lo = std::min(lo, r);
    hi = std::max(hi, r);
  }
  const double width =
      std::max(params_.rho_bin_px, (static_cast<double>(hi) - lo) / (kMaxRhoBins - 1) * 1.0001);
  const auto bins = std::min<uint32_t>(
      kMaxRhoBins, static_cast<uint32_t>((static_cast<double>(hi) - lo) / width) + 1);
  const bool by_polarity = params_.polarity_planes;
  const uint32_t keys = by_polarity ? 2 : 1;
  std::fill(rho_hist_.begin(), rho_hist_.begin() + keys * bins, 0u);
  std::fill(rho_sum_.begin(), rho_sum_.begin() + keys * bins, 0.0);
  const double inv_width = 1.0 / width;
  for (std::size_t k = 0; k < na_all; ++k) {
    const double r = rho_of[k];
    const auto b = std::min(bins - 1, static_cast<uint32_t>((r - lo) * inv_width));
    const uint32_t key = (by_polarity ? aon[k] * bins : 0u) + b;
    ++rho_hist_[key];
    rho_sum_[key] += r;
  }
  uint32_t best_bin = 0;
  uint32_t best_key = 0;
  uint32_t best_count = 0;
  for (uint32_t key = 0; key < keys; ++key) {
    const uint32_t* hist = &rho_hist_[key * bins];
    for (uint32_t b = 0; b < bins; ++b) {
      const uint32_t s = hist[b] + (b > 0 ? hist[b - 1] : 0) + (b + 1 < bins ? hist[b + 1] : 0);
      if (s > best_count) {
        best_count = s;
        best_bin = b;
        best_key = key;
      }
    }
  }
  if (best_count == 0) return false;
  // The plane's rho: the mean of the window's events.
  double sum = 0.0;
  for (uint32_t b = best_bin > 0 ? best_bin - 1 : 0; b <= std::min(best_bin + 1, bins - 1); ++b) {
    sum += rho_sum_[best_key * bins + b];
  }
  const double rho = sum / best_count;
  // The polarity the plane's inliers must have; 2 (no event's) matches any with `!=`. Branch
  // free (writes advanced by the test): which events are inliers follows no pattern a predictor
  // could learn.
  const uint8_t other = by_polarity ? static_cast<uint8_t>(1u - best_key) : uint8_t{2};
  const auto tol = static_cast<float>(params_.inlier_tol_px);
  const auto rho_f = static_cast<float>(rho);
  cand_.resize(na_all);
  uint32_t* const cand = cand_.data();
  std::size_t inliers = 0;
  for (std::size_t k = 0; k < na_all; ++k) {
    cand[inliers] = active_list_[k];
    inliers +=
        (std::abs(rho_of[k] - rho_f) <= tol) & (aon[k] != other) ? std::size_t{1} : std::size_t{0};
  }
  cand_.resize(inliers);
  plane.normal = m;
  plane.rho = rho;
  plane.votes = best_sum;
  plane.bin = best;
  plane.keys =
      by_polarity ? std::array<uint32_t, 2>{best_key, best_key + 1} : std::array<uint32_t, 2>{0, 2};
  CoherentInliers();
  RefinePlane(plane);
  return true;
}

void HoughDetector::CoherentInliers() {
  // Without branches: which cell an inlier falls in, and whether a neighbour joins, follow no
  // pattern a predictor could learn. Labels (cell_comp_, 0 between calls and on the border):
  // kSparse for cells with fewer than coherent_min_cell_inliers inliers (they neither join nor
  // link components: a plane through noise, sparse everywhere, must not percolate across the
  // sensor), kOpen for cells not yet reached, then the component 1, 2, ...
  constexpr int32_t kSparse = -2;
  constexpr int32_t kOpen = -1;
  const uint32_t stamp = NextStamp();
  uint32_t* const cells = cells_.data();
  std::size_t n_cells = 0;
  for (const uint32_t i : cand_) {
    const uint32_t c = cell_of_[i];
    const bool fresh = cell_stamp_[c] != stamp;
    cell_count_[c] = fresh ? 1u : cell_count_[c] + 1u;
    cell_stamp_[c] = stamp;
    cells[n_cells] = c;
    n_cells += fresh ? std::size_t{1} : std::size_t{0};
  }
  for (std::size_t k = 0; k < n_cells; ++k) {
    const uint32_t c = cells[k];
    cell_comp_[c] = cell_count_[c] >= params_.coherent_min_cell_inliers ? kOpen : kSparse;
  }
  uint32_t* const queue = queue_.data();
  int32_t comps = 0;
  int32_t best_comp = 0;
  uint32_t best_count = 0;
  for (std::size_t k = 0; k < n_cells; ++k) {
    const uint32_t seed = cells[k];
    if (cell_comp_[seed] != kOpen) continue;
    const int32_t id = ++comps;
    cell_comp_[seed] = id;
    queue[0] = seed;
    std::size_t end = 1;
    uint32_t count = 0;
    for (std::size_t q = 0; q < end; ++q) {
      const uint32_t c = queue[q];
      count += cell_count_[c];
      for (const uint32_t d : around_) {
        const uint32_t nb = c + d;
        const bool join = cell_comp_[nb] == kOpen;
        cell_comp_[nb] = join ? id : cell_comp_[nb];
        queue[end] = nb;
        end += join ? std::size_t{1} : std::size_t{0};
      }
    }
    if (count > best_count) {
      best_count = count;
      best_comp = id;
    }
  }
  std::size_t kept = 0;
  for (const uint32_t i : cand_) {
    cand_[kept] = i;
    kept += cell_comp_[cell_of_[i]] == best_comp ? std::size_t{1} : std::size_t{0};
  }
  cand_.resize(kept);
  for (std::size_t k = 0; k < n_cells; ++k) cell_comp_[cells[k]] = 0;
}

std::size_t HoughDetector::CellsOf(std::span<const uint32_t> events, uint32_t stamp,
                                   uint32_t* cells) {
  std::size_t n = 0;
  for (const uint32_t i : events) {
    const uint32_t c = cell_of_[i];
    const bool fresh = cell_stamp_[c] != stamp;
    cell_stamp_[c] = stamp;
    cells[n] = c;
    n += fresh ? std::size_t{1} : std::size_t{0};
  }
  return n;
}

void HoughDetector::RefinePlane(Plane& plane) {
  for (int it = 0; it < params_.refine_iterations; ++it) {
    if (cand_.size() < 3) return;
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    for (const uint32_t i : cand_) mean += Eigen::Vector3d(px_[i], py_[i], pt_[i]);
    mean /= static_cast<double>(cand_.size());
    Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
    for (const uint32_t i : cand_) {
      const Eigen::Vector3d d = Eigen::Vector3d(px_[i], py_[i], pt_[i]) - mean;
      cov.noalias() += d * d.transpose();
    }
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver;
    solver.computeDirect(cov);
    Eigen::Vector3d n = solver.eigenvectors().col(0);
    if (!n.allFinite() || n.squaredNorm() == 0.0) return;
    n.normalize();
    if (n.z() < 0.0) n = -n;
    plane.normal = n;
    plane.rho = n.dot(mean);
    // New inliers in the cells of the current ones, grown by one cell (the border's cells hold
    // no events), of the plane's polarity with polarity_planes.
    const uint32_t stamp = NextStamp();
    uint32_t* const cells = cells_.data();
    const std::size_t core = CellsOf(cand_, stamp, cells);
    std::size_t n_cells = core;
    for (std::size_t k = 0; k < core; ++k)
      n_cells = AddNeighbours(cells[k], stamp, 0, cells, n_cells);
    cand_next_.resize(n_);
    uint32_t* const out = cand_next_.data();
    std::size_t kept = 0;
    for (std::size_t k = 0; k < n_cells; ++k) {
      const uint32_t c = cells[k];
      for (uint32_t e = cell_start_[2 * c + plane.keys[0]]; e < cell_start_[2 * c + plane.keys[1]];
           ++e) {
        const uint32_t i = order_[e];
        const double d = n.x() * px_[i] + n.y() * py_[i] + n.z() * pt_[i] - plane.rho;
        out[kept] = i;
        kept += active_[i] != 0 && std::abs(d) <= params_.inlier_tol_px ? std::size_t{1}
                                                                        : std::size_t{0};
      }
    }
    cand_next_.resize(kept);
    cand_.swap(cand_next_);
  }
}

void HoughDetector::Grow(int32_t label) {
  // The cells of the plane's inliers, then, breadth first, every cell reached from them through
  // cells of at least grow_min_cell_events active events (the border's cells have none).
  const uint32_t stamp = NextStamp();
  uint32_t* const queue = queue_.data();
  std::size_t end = CellsOf(cand_, stamp, queue);
  const uint32_t min_events = params_.grow_min_cell_events;
  for (std::size_t q = 0; q < end; ++q)
    end = AddNeighbours(queue[q], stamp, min_events, queue, end);
  members_.resize(n_);
  uint32_t* const out = members_.data();
  std::size_t kept = 0;
  for (std::size_t q = 0; q < end; ++q) {
    const uint32_t c = queue[q];
    for (uint32_t e = cell_start_[2 * c]; e < cell_start_[2 * c + 2]; ++e) {
      const uint32_t i = order_[e];
      const bool active = active_[i] != 0;
      obj_of_[i] = active ? label : obj_of_[i];
      out[kept] = i;
      kept += active ? std::size_t{1} : std::size_t{0};
    }
  }
  members_.resize(kept);
}

void HoughDetector::SlopeOverTime(double& vx, double& vy) const {
  // Least-squares slopes of x and y over t (t in ms is pt_ / s).
  const double m = static_cast<double>(members_.size());
  double st = 0.0;
  double sx = 0.0;
  double sy = 0.0;
  for (const uint32_t i : members_) {
    st += pt_[i];
    sx += px_[i];
    sy += py_[i];
  }
  const double mt = st / m;
  const double mx = sx / m;
  const double my = sy / m;
  double ctt = 0.0;
  double cxt = 0.0;
  double cyt = 0.0;
  for (const uint32_t i : members_) {
    const double dt = pt_[i] - mt;
    ctt += dt * dt;
    cxt += (px_[i] - mx) * dt;
    cyt += (py_[i] - my) * dt;
  }
  vx = 0.0;
  vy = 0.0;
  if (ctt <= 1e-12) return;
  const double per_ms = params_.time_scale_px_per_ms * 1000.0;  // px/tau -> px/s
  vx = cxt / ctt * per_ms;
  vy = cyt / ctt * per_ms;
}

bool HoughDetector::NormalFlow(const Object& o, double& vx, double& vy) {
  const std::size_t m = members_.size();
  const std::size_t samples = std::min<std::size_t>(params_.flow_samples, m);
  const double stride = static_cast<double>(m) / static_cast<double>(samples);
  const double offset = rng_.Uniform() * stride;
  const int r = params_.flow_radius_px;
  const double reach = params_.flow_normal_reach_px;
  const double inv_s = 1.0 / params_.time_scale_px_per_ms;  // tau to ms
  const auto min_nb = static_cast<double>(params_.flow_min_neighbours);
  flow_nx_.clear();
  flow_ny_.clear();
  flow_vn_.clear();
  // The object's events sorted by (polarity, row of its box, column), slice order kept among
  // equal keys, so that the events of a row between two columns are one contiguous range. A
  // dense box (most objects) is indexed by pixel: one counting sort whose starts give each range
  // directly. A sparse one (a wide box of few events, on a large sensor) is indexed by row: two
  // stable counting sorts (by column, then by polarity and row) and a binary search on the
  // column. Either costs O(m + the keys indexed); both order the events alike.
  const int bx0 = o.x_min;
  const int by0 = o.y_min;
  const int bx1 = o.x_max;
  const int by1 = o.y_max;
  const auto bw = static_cast<std::size_t>(bx1 - bx0 + 1);
  const auto bh = static_cast<std::size_t>(by1 - by0 + 1);
  const bool by_pixel = 2 * bw * bh <= kFlowPixelIndexPerEvent * m + kFlowPixelIndexBase;
  const std::size_t columns = by_pixel ? bw : 1;  // keys per (polarity, row)
  auto column_of = [&](uint32_t i) {
    return static_cast<std::size_t>(static_cast<int>(px_[i]) - bx0);
  };
  auto key_of = [&](uint32_t i) {
    const std::size_t row = static_cast<std::size_t>(on_[i]) * bh +
                            static_cast<std::size_t>(static_cast<int>(py_[i]) - by0);
    return row * columns + (by_pixel ? column_of(i) : 0);
  };
  auto counting_sort = [&](std::size_t keys, auto&& key, auto&& in, auto&& place) {
    // Counts, their running sums (each key's end), then the events placed from the last one
    // back, each end stepped down to its key's start: stable, and the starts are left in place.
    flow_start_.assign(keys + 1, 0);
    for (const uint32_t i : in) ++flow_start_[key(i)];
    for (std::size_t k = 1; k < keys; ++k) flow_start_[k] += flow_start_[k - 1];
    flow_start_[keys] = static_cast<uint32_t>(in.size());
    for (std::size_t j = in.size(); j-- > 0;) {
      const uint32_t i = in[j];
      place(--flow_start_[key(i)], i);
    }
  };
  std::span<const uint32_t> sorted = members_;
  if (!by_pixel) {
    flow_order_.resize(m);
    counting_sort(bw, column_of, members_, [&](uint32_t at, uint32_t i) { flow_order_[at] = i; });
    sorted = flow_order_;
  }
  flow_points_.resize(m);
  counting_sort(2 * bh * columns, key_of, sorted, [&](uint32_t at, uint32_t i) {
    flow_points_[at] = {px_[i], py_[i], pt_[i]};
  });
  // Visits the object's events of polarity pol within the pixel box [x0, x1] x [y0, y1].
  auto visit = [&](int x0, int x1, int y0, int y1, uint8_t pol, auto&& fn) {
    x0 = std::max(x0, bx0);
    x1 = std::min(x1, bx1);
    if (x0 > x1) return;
    const auto fx1 = static_cast<float>(x1);
    for (int y = std::max(y0, by0); y <= std::min(y1, by1); ++y) {
      const std::size_t row =
          (static_cast<std::size_t>(pol) * bh + static_cast<std::size_t>(y - by0)) * columns;
      const FlowPoint* p;
      const FlowPoint* end;
      if (by_pixel) {
        p = flow_points_.data() + flow_start_[row + static_cast<std::size_t>(x0 - bx0)];
        end = flow_points_.data() + flow_start_[row + static_cast<std::size_t>(x1 - bx0) + 1];
      } else {
        end = flow_points_.data() + flow_start_[row + 1];
        const FlowPoint* const begin = flow_points_.data() + flow_start_[row];
        p = std::lower_bound(begin, end, static_cast<float>(x0),
                             [](const FlowPoint& q, float x) { return q.x < x; });
      }
      for (; p != end && p->x <= fx1; ++p) fn(*p);
    }
  };
  for (std::size_t j = 0; j < samples; ++j) {
    const auto at =
        std::min(m - 1, static_cast<std::size_t>(offset + static_cast<double>(j) * stride));
    const uint32_t i = members_[at];
    const int x = static_cast<int>(px_[i]);
    const int y = static_cast<int>(py_[i]);
    const uint8_t pol = on_[i];
    // Pass 1: the local edge normal, from the time surface t(x, y) fitted in a square window, or
    // from the spatial spread where the fit is ill-conditioned (a band thinner than the window).
    double n = 0.0, sx = 0.0, sy = 0.0, st = 0.0;
    double sxx = 0.0, sxy = 0.0, syy = 0.0, sxt = 0.0, syt = 0.0;
    visit(x - r, x + r, y - r, y + r, pol, [&](const FlowPoint& e) {
      const double dx = e.x - px_[i];
      const double dy = e.y - py_[i];
      const double dt = (e.t - pt_[i]) * inv_s;  // ms
      n += 1.0;
      sx += dx;
      sy += dy;
      st += dt;
      sxx += dx * dx;
      sxy += dx * dy;
      syy += dy * dy;
      sxt += dx * dt;
      syt += dy * dt;
    });
    if (n < min_nb) continue;
    const double cxx = sxx - sx * sx / n;
    const double cxy = sxy - sx * sy / n;
    const double cyy = syy - sy * sy / n;
    const double cxt = sxt - sx * st / n;
    const double cyt = syt - sy * st / n;
    const double det = cxx * cyy - cxy * cxy;
    const double tr = cxx + cyy;
    if (tr <= 0.0) continue;
    double nx = 0.0;
    double ny = 0.0;
    if (det >= 0.05 * tr * tr) {
      nx = cyy * cxt - cxy * cyt;  // the gradient of t, up to the factor 1/det > 0
      ny = cxx * cyt - cxy * cxt;
    } else {
      // The minor axis of the spatial covariance: the normal of a thin band.
      const double half = 0.5 * (cxx - cyy);
      const double lmin = 0.5 * tr - std::sqrt(half * half + cxy * cxy);
      nx = cxy;
      ny = lmin - cxx;
      if (std::abs(nx) + std::abs(ny) < 1e-12) {
        nx = cxx <= cyy ? 1.0 : 0.0;
        ny = cxx <= cyy ? 0.0 : 1.0;
      }
    }
    const double norm = std::sqrt(nx * nx + ny * ny);
    if (!(norm > 0.0)) continue;
    nx /= norm;
    ny /= norm;
    // Pass 2: the normal speed, the slope of the position along the normal over time, in a strip
    // narrow along the edge and long across it (a window that cut the band across would bias
    // the slope low).
    const double ext_x = std::abs(nx) * reach + std::abs(ny) * r;
    const double ext_y = std::abs(ny) * reach + std::abs(nx) * r;
    double m2 = 0.0, su = 0.0, st2 = 0.0, sut = 0.0, stt = 0.0;
    visit(static_cast<int>(std::floor(x - ext_x)), static_cast<int>(std::ceil(x + ext_x)),
          static_cast<int>(std::floor(y - ext_y)), static_cast<int>(std::ceil(y + ext_y)), pol,
          [&](const FlowPoint& e) {
            const double dx = e.x - px_[i];
            const double dy = e.y - py_[i];
            const double u = nx * dx + ny * dy;
            const double w = -ny * dx + nx * dy;
            // In the strip or not as a 0/1 weight (the same sums as skipping, without a branch).
            const double in = std::abs(w) <= r && std::abs(u) <= reach ? 1.0 : 0.0;
            const double dt = (e.t - pt_[i]) * inv_s;
            const double win = in * dt;
            m2 += in;
            su += in * u;
            st2 += win;
            sut += u * win;
            stt += dt * win;
          });
    if (m2 < min_nb) continue;
    const double ctt = stt - st2 * st2 / m2;
    if (ctt <= 1e-9 * m2) continue;
    const double vn = (sut - su * st2 / m2) / ctt;  // px per ms
    flow_nx_.push_back(nx);
    flow_ny_.push_back(ny);
    flow_vn_.push_back(vn);
  }
  const std::size_t k = flow_nx_.size();
  if (k < 3) return false;
  // Robust least squares of n . v = v_n (Cauchy weights); a direction the normals do not span
  // (one edge orientation) gets no component: the minimum-norm solution.
  double scale = 0.0;
  for (const double v : flow_vn_) scale += std::abs(v);
  scale = 0.25 * scale / static_cast<double>(k) + 0.02;
  double v0 = 0.0;
  double v1 = 0.0;
  for (int it = 0; it < kFlowIterations; ++it) {
    double a00 = 0.0, a01 = 0.0, a11 = 0.0, b0 = 0.0, b1 = 0.0;
    for (std::size_t q = 0; q < k; ++q) {
      const double gx = flow_nx_[q];
      const double gy = flow_ny_[q];
      double w = 1.0;
      if (it > 0) {
        const double res = (gx * v0 + gy * v1 - flow_vn_[q]) / scale;
        w = 1.0 / (1.0 + res * res);
      }
      a00 += w * gx * gx;
      a01 += w * gx * gy;
      a11 += w * gy * gy;
      b0 += w * gx * flow_vn_[q];
      b1 += w * gy * flow_vn_[q];
    }
    const double half = 0.5 * (a00 - a11);
    const double root = std::sqrt(half * half + a01 * a01);
    const double lmax = 0.5 * (a00 + a11) + root;
    const double lmin = 0.5 * (a00 + a11) - root;
    if (!(lmax > 0.0)) return false;
    if (lmin >= kFlowRankCutoff * lmax) {
      const double det = a00 * a11 - a01 * a01;
      v0 = (a11 * b0 - a01 * b1) / det;
      v1 = (a00 * b1 - a01 * b0) / det;
    } else {
      // Major eigenvector of A.
      double ex = a01;
      double ey = lmax - a00;
      if (std::abs(ex) + std::abs(ey) < 1e-12 * lmax) {
        ex = a00 >= a11 ? 1.0 : 0.0;
        ey = a00 >= a11 ? 0.0 : 1.0;
      }
      const double en = std::sqrt(ex * ex + ey * ey);
      ex /= en;
      ey /= en;
      const double c = (ex * b0 + ey * b1) / lmax;
      v0 = c * ex;
      v1 = c * ey;
    }
  }
  if (!std::isfinite(v0) || !std::isfinite(v1)) return false;
  vx = v0 * 1000.0;
  vy = v1 * 1000.0;
  return true;
}

void HoughDetector::Describe(int32_t label, Object& o) {
  members_.clear();
  for (std::size_t i = 0; i < n_; ++i) {
    if (obj_of_[i] == label) members_.push_back(static_cast<uint32_t>(i));
  }
  o.event_count = static_cast<uint32_t>(members_.size());
  o.t_ref_us = t_ref_;
  if (members_.empty()) return;
  float x0 = std::numeric_limits<float>::max();
  float y0 = x0;
  float x1 = std::numeric_limits<float>::lowest();
  float y1 = x1;
  double sx = 0.0;
  double sy = 0.0;
  double st = 0.0;
  uint32_t on = 0;
  for (const uint32_t i : members_) {
    on += on_[i];
    x0 = std::min(x0, px_[i]);
    x1 = std::max(x1, px_[i]);
    y0 = std::min(y0, py_[i]);
    y1 = std::max(y1, py_[i]);
    sx += px_[i];
    sy += py_[i];
    st += pt_[i];
  }
  const double m = static_cast<double>(members_.size());
  o.x_min = static_cast<int>(x0);
  o.x_max = static_cast<int>(x1);
  o.y_min = static_cast<int>(y0);
  o.y_max = static_cast<int>(y1);
  o.on_events = on;
  o.cx = sx / m;
  o.cy = sy / m;
  const double mean_ms = st / m / params_.time_scale_px_per_ms;
  o.t_mean_us = t_ref_ + static_cast<int64_t>(std::llround(mean_ms * 1000.0));
  double vx = 0.0;
  double vy = 0.0;
  switch (params_.velocity) {
    case VelocityMethod::kNormalFlow:
      if (!NormalFlow(o, vx, vy)) {
        ++counters_.flow_fallbacks;
        SlopeOverTime(vx, vy);
      }
      break;
    case VelocityMethod::kPositionOverTime:
      SlopeOverTime(vx, vy);
      break;
    case VelocityMethod::kPlaneNormal: {
      const Eigen::Vector3d& n = o.normal;
      const double nxy2 = n.x() * n.x() + n.y() * n.y();
      if (nxy2 > 1e-12) {
        const double f = -n.z() * params_.time_scale_px_per_ms * 1000.0 / nxy2;
        vx = f * n.x();
        vy = f * n.y();
      }
      break;
    }
  }
  o.vx_px_s = vx;
  o.vy_px_s = vy;
}

namespace {

/// Whether two objects move alike and face each other across a gap along their motion.
bool Compatible(const Object& a, const Object& b, const HoughDetector::Params& p) {
  // Each must be one edge, of opposite dominant polarities: a uniform shape's leading and
  // trailing edges (two whole objects show both polarities each).
  const double on_a = static_cast<double>(a.on_events) / std::max<uint32_t>(1, a.event_count);
  const double on_b = static_cast<double>(b.on_events) / std::max<uint32_t>(1, b.event_count);
  const double pure = p.merge_polarity_purity;
  if (!((on_a >= pure && on_b <= 1.0 - pure) || (on_a <= 1.0 - pure && on_b >= pure))) return false;
  const double sa = a.speed_px_s();
  const double sb = b.speed_px_s();
  if (sa <= 0.0 || sb <= 0.0) return false;
  const double cos_angle = (a.vx_px_s * b.vx_px_s + a.vy_px_s * b.vy_px_s) / (sa * sb);
  if (cos_angle < std::cos(p.merge_angle_deg * kPi / 180.0)) return false;
  if (std::abs(sa - sb) > p.merge_speed_ratio * std::max(sa, sb)) return false;
  double ux = a.vx_px_s / sa + b.vx_px_s / sb;
  double uy = a.vy_px_s / sa + b.vy_px_s / sb;
  const double un = std::hypot(ux, uy);
  if (un <= 0.0) return false;
  ux /= un;
  uy /= un;
  // Project each box on the motion direction u and on its perpendicular w.
  auto project = [](const Object& o, double dx, double dy, double& lo, double& hi) {
    lo = std::numeric_limits<double>::max();
    hi = std::numeric_limits<double>::lowest();
    for (const double x : {o.x_min - 0.5, o.x_max + 0.5}) {
      for (const double y : {o.y_min - 0.5, o.y_max + 0.5}) {
        const double v = x * dx + y * dy;
        lo = std::min(lo, v);
        hi = std::max(hi, v);
      }
    }
  };
  double au0 = 0.0, au1 = 0.0, bu0 = 0.0, bu1 = 0.0;
  double aw0 = 0.0, aw1 = 0.0, bw0 = 0.0, bw1 = 0.0;
  project(a, ux, uy, au0, au1);
  project(b, ux, uy, bu0, bu1);
  project(a, -uy, ux, aw0, aw1);
  project(b, -uy, ux, bw0, bw1);
  const double gap = std::max(au0, bu0) - std::min(au1, bu1);
  if (gap > p.merge_gap_px) return false;
  const double overlap = std::min(aw1, bw1) - std::max(aw0, bw0);
  return overlap >= 0.5 * std::min(aw1 - aw0, bw1 - bw0);
}

}  // namespace

void HoughDetector::Merge(std::vector<Object>& out) {
  bool merged = true;
  while (merged) {
    merged = false;
    for (std::size_t i = 0; i < out.size() && !merged; ++i) {
      for (std::size_t j = i + 1; j < out.size() && !merged; ++j) {
        if (!Compatible(out[i], out[j], params_)) continue;
        const auto li = static_cast<int32_t>(i);
        const auto lj = static_cast<int32_t>(j);
        for (std::size_t e = 0; e < n_; ++e) {
          if (obj_of_[e] == lj) {
            obj_of_[e] = li;
          } else if (obj_of_[e] > lj) {
            --obj_of_[e];
          }
        }
        Object o = out[i].event_count >= out[j].event_count ? out[i] : out[j];
        o.fragments = out[i].fragments + out[j].fragments;
        Describe(li, o);
        out[i] = o;
        out.erase(out.begin() + static_cast<std::ptrdiff_t>(j));
        ++counters_.merges;
        merged = true;
      }
    }
  }
}

namespace {

/// A key of a slice's content that does not change when every time is shifted by the same
/// amount: its size and every (size / 16)-th event (16 to 31 of them; all of a smaller slice),
/// their times taken from the first event's.
/// The same events thus get the same random numbers whatever the recording's time origin (a
/// file and its conversion to another format with another origin give the same objects).
uint64_t SliceKey(EventSpan slice) {
  uint64_t h = Mix64(slice.size());
  if (slice.empty()) return h;
  constexpr std::size_t kSampled = 16;
  const std::size_t step = std::max<std::size_t>(1, slice.size() / kSampled);
  const int64_t t0 = slice.front().t;
  for (std::size_t i = 0; i < slice.size(); i += step) {
    const Event& e = slice[i];
    // Unsigned: damaged times may span the whole int64 range.
    h = Mix64(h ^ (static_cast<uint64_t>(e.t) - static_cast<uint64_t>(t0)));
    h = Mix64(h ^ (uint64_t{e.x} | uint64_t{e.y} << 16 | uint64_t{e.on} << 32));
  }
  return h;
}

}  // namespace

void HoughDetector::Detect(EventSpan slice, std::vector<Object>& out) {
  const auto start = SteadyClock::now();
  out.clear();
  ++counters_.slices;
  counters_.stage.events_in += slice.size();
  Prepare(slice);
  votes_.clear();
  rng_ = SplitMix64(params_.seed ^ SliceKey(slice), "hough/slice");
  int rounds = 0;
  int dropped_in_a_row = 0;
  Plane plane;
  while (static_cast<int>(out.size()) < params_.max_objects && rounds < params_.max_rounds &&
         dropped_in_a_row < params_.max_dropped_in_a_row) {
    ++rounds;
    ++dropped_in_a_row;  // reset when the round yields an object
    if (!FindPlane(plane)) break;
    if (cand_.size() < params_.min_plane_inliers) {
      // Drop the plane's inliers and its votes, so the next round finds another peak.
      Deactivate(cand_);
      std::size_t kept = 0;
      MarkRegion(plane.bin);
      for (const Vote& v : votes_) {
        if (!InRegion(v.bin)) votes_[kept++] = v;
      }
      votes_.resize(kept);
      ++counters_.rejected;
      continue;
    }
    const auto label = static_cast<int32_t>(out.size());
    if (params_.grow) {
      Grow(label);
    } else {
      members_.assign(cand_.begin(), cand_.end());
      for (const uint32_t i : members_) obj_of_[i] = label;
    }
    if (members_.size() < params_.min_object_events ||
        static_cast<double>(members_.size()) <
            params_.min_cell_density * static_cast<double>(OccupiedCells(members_))) {
      for (const uint32_t i : members_) obj_of_[i] = -1;
      Deactivate(members_);
      Deactivate(cand_);
      ++counters_.rejected;
      continue;
    }
    Deactivate(members_);
    dropped_in_a_row = 0;
    Object o;
    o.normal = plane.normal;
    o.rho = plane.rho;
    o.votes = plane.votes;
    o.plane_inliers = static_cast<uint32_t>(cand_.size());
    Describe(label, o);
    out.push_back(o);
  }
  counters_.rounds += static_cast<uint64_t>(rounds);
  if (params_.merge_fragments && out.size() > 1) Merge(out);

  // Largest first; the assignment follows the new order.
  std::array<int32_t, kMaxObjects> orig{};
  for (std::size_t k = 0; k < out.size(); ++k) orig[k] = static_cast<int32_t>(k);
  for (std::size_t k = 1; k < out.size(); ++k) {
    for (std::size_t j = k; j > 0; --j) {
      const Object& a = out[j - 1];
      const Object& b = out[j];
      const bool swap = b.event_count > a.event_count ||
                        (b.event_count == a.event_count &&
                         (b.y_min < a.y_min || (b.y_min == a.y_min && b.x_min < a.x_min)));
      if (!swap) break;
      std::swap(out[j - 1], out[j]);
      std::swap(orig[j - 1], orig[j]);
    }
  }
  std::array<int32_t, kMaxObjects> new_of{};
  for (std::size_t k = 0; k < out.size(); ++k) {
    new_of[static_cast<std::size_t>(orig[k])] = static_cast<int32_t>(k);
  }
  uint64_t assigned = 0;
  for (std::size_t i = 0; i < n_; ++i) {
    if (obj_of_[i] >= 0) {
      obj_of_[i] = new_of[static_cast<std::size_t>(obj_of_[i])];
      ++assigned;
    }
  }
  counters_.objects += out.size();
  counters_.stage.events_out += assigned;
  counters_.stage.seconds += SecondsSince(start);
}

}  // namespace noctua
