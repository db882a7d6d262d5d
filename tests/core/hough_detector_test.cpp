#include "core/hough_detector.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <iostream>
#include <numbers>
#include <string>
#include <vector>

#include "core/check.hpp"
#include "core/random.hpp"
#include "core/synth/objects.hpp"
#include "tests/testing/alloc_counter.hpp"
#include "tools/eval/detection_eval.hpp"

namespace noctua {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

/// Direction error in degrees between a detected velocity and a true one.
double AngleDeg(double ax, double ay, double bx, double by) {
  const double c = (ax * bx + ay * by) / (std::hypot(ax, ay) * std::hypot(bx, by));
  return std::acos(std::clamp(c, -1.0, 1.0)) / kDeg;
}

/// A hand-made bar: width w across, length len along, centred at (cx, cy) at t = 0, moving along
/// its unit normal (angle alpha_deg from +x) at speed px/s for duration_us. Each pixel the leading
/// edge crosses fires `per` ON events spread evenly over the crossing (OFF at the trailing edge).
std::vector<Event> Bar(double cx, double cy, double alpha_deg, double w, double len, double speed,
                       int64_t duration_us, int per = 3) {
  const double nx = std::cos(alpha_deg * kDeg);
  const double ny = std::sin(alpha_deg * kDeg);
  const double v = speed / 1e6;  // px per us
  const double travel = v * static_cast<double>(duration_us);
  const int reach = static_cast<int>(std::ceil(w + len + travel)) + 2;
  std::vector<Event> ev;
  for (int y = static_cast<int>(cy) - reach; y <= static_cast<int>(cy) + reach; ++y) {
    for (int x = static_cast<int>(cx) - reach; x <= static_cast<int>(cx) + reach; ++x) {
      if (x < 0 || y < 0 || x >= 240 || y >= 180) continue;
      const double u = nx * (x - cx) + ny * (y - cy);
      const double along = -ny * (x - cx) + nx * (y - cy);
      if (std::abs(along) > len / 2) continue;
      for (const double edge : {w / 2, -w / 2}) {
        for (int j = 0; j < per; ++j) {
          // The edge at u_e(t) = edge + v t covers the pixel [u - 0.5, u + 0.5] fraction
          // (j+0.5)/per.
          const double t = (u - 0.5 + (j + 0.5) / per - edge) / v;
          if (t < 0.0 || t >= static_cast<double>(duration_us)) continue;
          ev.push_back({static_cast<int64_t>(t), static_cast<uint16_t>(x), static_cast<uint16_t>(y),
                        edge > 0});
        }
      }
    }
  }
  return ev;
}

std::vector<Event> Merge(std::vector<Event> a, const std::vector<Event>& b) {
  a.insert(a.end(), b.begin(), b.end());
  std::sort(a.begin(), a.end(), [](const Event& p, const Event& q) {
    if (p.t != q.t) return p.t < q.t;
    if (p.y != q.y) return p.y < q.y;
    return p.x != q.x ? p.x < q.x : p.on < q.on;
  });
  return a;
}

const Object* Nearest(const std::vector<Object>& objects, double x, double y) {
  const Object* best = nullptr;
  double best_d = 1e300;
  for (const Object& o : objects) {
    const double d = std::hypot(o.cx - x, o.cy - y);
    if (d < best_d) {
      best_d = d;
      best = &o;
    }
  }
  return best;
}

// Whatever triples the seed draws: the bar's leading (ON) and trailing (OFF) edges are parallel
// planes 2.8 px apart along the normal, and a plane fitted to both is tilted (with planes of both
// polarities, 11 of these 96 runs fail, the worst with a normal 7.6 deg off and 1.8x the speed).
TEST(HoughDetectorTest, ASingleMovingBarIsOneObjectWithItsVelocity) {
  for (const double alpha : {0.0, 30.0, 135.0, 250.0}) {
    const double speed = 500.0;
    const auto ev = Bar(120, 90, alpha, 4, 40, speed, 10000);
    ASSERT_GT(ev.size(), 800u);
    for (const VelocityMethod method :
         {VelocityMethod::kNormalFlow, VelocityMethod::kPlaneNormal}) {
      for (uint64_t seed = 1; seed <= 12; ++seed) {
        SCOPED_TRACE("alpha " + std::to_string(alpha) + ", seed " + std::to_string(seed) +
                     (method == VelocityMethod::kPlaneNormal ? ", plane normal" : ", normal flow"));
        HoughDetector::Params p;
        p.velocity = method;
        p.seed = seed;
        HoughDetector detector(p);
        std::vector<Object> out;
        detector.Detect(ev, out);
        ASSERT_EQ(out.size(), 1u);
        const Object& o = out[0];
        // A straight edge: its plane's normal flow is the velocity too.
        EXPECT_LT(AngleDeg(o.vx_px_s, o.vy_px_s, std::cos(alpha * kDeg), std::sin(alpha * kDeg)),
                  3.0);
        EXPECT_NEAR(o.speed_px_s(), speed, 0.1 * speed);
        EXPECT_GE(o.event_count, ev.size() * 95 / 100);
        // The centroid sits at the bar's centre at mid-slice (2.5 px along the motion).
        EXPECT_NEAR(o.cx, 120 + 2.5 * std::cos(alpha * kDeg), 1.5);
        EXPECT_NEAR(o.cy, 90 + 2.5 * std::sin(alpha * kDeg), 1.5);
        // The plane's normal lies in the plane spanned by the motion direction and time.
        const double normal_azimuth = std::atan2(o.normal.y(), o.normal.x()) / kDeg;
        const double off = std::fmod(std::abs(normal_azimuth - alpha) + 360.0, 180.0);
        EXPECT_LT(std::min(off, 180.0 - off), 5.0);
      }
    }
  }
}

// The paths the defaults leave out: planes of both polarities, a grid whose last cells are cut
// by the sensor's edge (7 px cells on 240 x 180) and the largest sampling radius (4 cells), near
// the sensor's corner. The bar is found whole; with planes of one polarity, with its velocity.
TEST(HoughDetectorTest, OtherGridsAndPlanesOfBothPolaritiesFindTheBar) {
  const auto ev = Bar(200, 150, 0.0, 4, 40, 500.0, 10000);
  for (const bool polarity_planes : {false, true}) {
    for (const auto& [cell, radius] : std::vector<std::pair<int, double>>{{7, 28.0}, {3, 2.0}}) {
      SCOPED_TRACE("polarity_planes " + std::to_string(polarity_planes) + ", cell " +
                   std::to_string(cell) + " px, radius " + std::to_string(radius) + " px");
      HoughDetector::Params p;
      p.polarity_planes = polarity_planes;
      p.cell_px = cell;
      p.sample_radius_px = radius;
      p.velocity = VelocityMethod::kPlaneNormal;
      HoughDetector detector(p);
      std::vector<Object> out;
      detector.Detect(ev, out);
      ASSERT_EQ(out.size(), 1u);
      EXPECT_GE(out[0].event_count, ev.size() * 95 / 100);
      // With both polarities in a plane its normal may be tilted by the two edges (above).
      if (!polarity_planes) continue;
      EXPECT_LT(AngleDeg(out[0].vx_px_s, out[0].vy_px_s, 1.0, 0.0), 5.0);
      EXPECT_NEAR(out[0].speed_px_s(), 500.0, 50.0);
    }
  }
}

// The normal-flow fits index an object's events by pixel when its box is dense and by row when
// it is sparse (a long diagonal edge: a large box, few events per pixel of it); both must give
// the edge's velocity.
TEST(HoughDetectorTest, NormalFlowOfDenseAndSparseBoxes) {
  for (const double alpha : {0.0, 45.0}) {
    SCOPED_TRACE("alpha " + std::to_string(alpha));
    const double speed = 500.0;
    const auto ev = Bar(120, 90, alpha, 1, 170, speed, 10000, 1);
    HoughDetector detector;
    std::vector<Object> out;
    detector.Detect(ev, out);
    ASSERT_EQ(out.size(), 1u);
    const Object& o = out[0];
    const double keys = 2.0 * (o.x_max - o.x_min + 1) * (o.y_max - o.y_min + 1);
    const double pixel_index_limit = 8.0 * o.event_count + 4096.0;  // kFlowPixelIndex*
    if (alpha == 0.0) {
      EXPECT_LE(keys, pixel_index_limit) << "the case must take the pixel index";
    } else {
      EXPECT_GT(keys, pixel_index_limit) << "the case must take the row index";
    }
    EXPECT_LT(AngleDeg(o.vx_px_s, o.vy_px_s, std::cos(alpha * kDeg), std::sin(alpha * kDeg)), 3.0);
    EXPECT_NEAR(o.speed_px_s(), speed, 0.1 * speed);
    EXPECT_EQ(detector.counters().flow_fallbacks, 0u) << "the local fits found their events";
  }
}

TEST(HoughDetectorTest, TwoBarsMovingDifferentlyAreTwoObjects) {
  const auto a = Bar(60, 60, 0, 4, 36, 500, 10000);
  const auto b = Bar(170, 120, 100, 5, 30, 800, 10000);
  HoughDetector detector;
  std::vector<Object> out;
  detector.Detect(Merge(a, b), out);
  ASSERT_EQ(out.size(), 2u);
  const Object* oa = Nearest(out, 62.5, 60);
  const Object* ob = Nearest(out, 170 + 4 * std::cos(100 * kDeg), 120 + 4 * std::sin(100 * kDeg));
  ASSERT_TRUE(oa != nullptr && ob != nullptr && oa != ob);
  EXPECT_LT(AngleDeg(oa->vx_px_s, oa->vy_px_s, 1, 0), 3.0);
  EXPECT_LT(AngleDeg(ob->vx_px_s, ob->vy_px_s, std::cos(100 * kDeg), std::sin(100 * kDeg)), 3.0);
  EXPECT_NEAR(oa->speed_px_s(), 500, 50);
  EXPECT_NEAR(ob->speed_px_s(), 800, 80);
  // Each object holds its own bar's events (assignment by position).
  const auto assigned = detector.assignment();
  const auto ev = Merge(a, b);
  ASSERT_EQ(assigned.size(), ev.size());
  const auto ia = static_cast<int32_t>(oa - out.data());
  for (std::size_t i = 0; i < ev.size(); ++i) {
    if (assigned[i] < 0) continue;
    EXPECT_EQ(assigned[i] == ia, ev[i].x < 120) << i;
  }
}

TEST(HoughDetectorTest, TwoEllipsesGetTheirFullVelocities) {
  // Curved outlines: every edge gives only its normal flow; the objects' velocities come from
  // combining them.
  synth::Scene scene;
  synth::MovingObject a;
  a.shape = synth::Shape::kEllipse;
  a.x0_px = 55;
  a.y0_px = 80;
  a.half_width_px = 15;
  a.half_height_px = 10;
  a.vx_px_s = 400;
  a.vy_px_s = 200;
  a.contrast = 1.0;
  synth::MovingObject b = a;
  b.x0_px = 175;
  b.y0_px = 100;
  b.half_width_px = 9;
  b.half_height_px = 14;
  b.vx_px_s = -300;
  b.vy_px_s = -450;
  b.contrast = -0.8;
  scene.objects = {a, b};
  scene.duration_us = 40000;
  synth::EventParams ep;
  ep.noise_rate_hz = 0.0;
  const auto data = synth::GenerateEvents(scene, ep, 5);
  std::vector<Event> slice;
  for (const Event& e : data.events) {
    if (e.t >= 20000 && e.t < 30000) slice.push_back(e);
  }
  HoughDetector detector;
  std::vector<Object> out;
  detector.Detect(slice, out);
  ASSERT_EQ(out.size(), 2u);
  for (const auto& truth : scene.objects) {
    const synth::ObjectState s = synth::StateAt(truth, 25000);
    const Object* o = Nearest(out, s.cx, s.cy);
    ASSERT_NE(o, nullptr);
    EXPECT_LT(std::hypot(o->cx - s.cx, o->cy - s.cy), 2.0);
    EXPECT_LT(AngleDeg(o->vx_px_s, o->vy_px_s, s.vx_px_s, s.vy_px_s), 3.0);
    EXPECT_NEAR(o->speed_px_s(), std::hypot(s.vx_px_s, s.vy_px_s), 0.05 * 540);
  }
}

std::vector<std::vector<Event>> SyntheticSlices(uint64_t seed, std::size_t size) {
  const synth::Scene scene = synth::RandomScene({}, seed);
  const auto data = synth::GenerateEvents(scene, {}, seed);
  std::vector<std::vector<Event>> slices;
  for (std::size_t at = 0; at + size <= data.events.size(); at += size) {
    slices.emplace_back(data.events.begin() + static_cast<std::ptrdiff_t>(at),
                        data.events.begin() + static_cast<std::ptrdiff_t>(at + size));
  }
  return slices;
}

void ExpectSame(const std::vector<Object>& a, const std::vector<Object>& b) {
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t k = 0; k < a.size(); ++k) {
    EXPECT_EQ(a[k].x_min, b[k].x_min);
    EXPECT_EQ(a[k].y_max, b[k].y_max);
    EXPECT_EQ(a[k].event_count, b[k].event_count);
    EXPECT_EQ(a[k].plane_inliers, b[k].plane_inliers);
    EXPECT_EQ(a[k].votes, b[k].votes);
    EXPECT_EQ(a[k].cx, b[k].cx);
    EXPECT_EQ(a[k].vx_px_s, b[k].vx_px_s);
    EXPECT_EQ(a[k].vy_px_s, b[k].vy_px_s);
    EXPECT_EQ(a[k].normal, b[k].normal);
  }
}

TEST(HoughDetectorTest, ResultsDependOnTheSeedAndSliceOnlyNotOnHistory) {
  const auto slices = SyntheticSlices(3, 2000);
  ASSERT_GE(slices.size(), 10u);
  HoughDetector with_history;
  std::vector<Object> out;
  for (std::size_t k = 0; k < 9; ++k) with_history.Detect(slices[k], out);
  std::vector<Object> a;
  with_history.Detect(slices[9], a);
  HoughDetector fresh;
  std::vector<Object> b;
  fresh.Detect(slices[9], b);
  ASSERT_FALSE(a.empty());
  ExpectSame(a, b);
  std::vector<Object> c;
  fresh.Detect(slices[9], c);
  ExpectSame(a, c);
  // Another seed draws other triples (the votes differ), yet finds the same objects here.
  HoughDetector::Params p;
  p.seed = 99;
  HoughDetector other(p);
  std::vector<Object> d;
  other.Detect(slices[9], d);
  ASSERT_EQ(d.size(), a.size());
  bool votes_differ = false;
  for (std::size_t k = 0; k < a.size(); ++k) {
    votes_differ = votes_differ || d[k].votes != a[k].votes || d[k].normal != a[k].normal;
  }
  EXPECT_TRUE(votes_differ);
}

TEST(HoughDetectorTest, ResultsDoNotDependOnTheTimeOrigin) {
  // The same events with every time shifted (a recording and its conversion to a format with
  // another time origin) give the same objects, with their times shifted alike.
  const auto slices = SyntheticSlices(5, 2000);
  ASSERT_GE(slices.size(), 4u);
  constexpr int64_t kShift = 4'000'000'017;  // about 67 minutes, and odd
  HoughDetector detector;
  for (std::size_t k = 0; k < 4; ++k) {
    std::vector<Event> shifted = slices[k];
    for (Event& e : shifted) e.t += kShift;
    std::vector<Object> a;
    std::vector<Object> b;
    detector.Detect(slices[k], a);
    detector.Detect(shifted, b);
    ASSERT_FALSE(a.empty());
    ExpectSame(a, b);
    for (std::size_t i = 0; i < a.size(); ++i) EXPECT_EQ(b[i].t_ref_us, a[i].t_ref_us + kShift);
  }
}

TEST(HoughDetectorTest, DetectDoesNotAllocateAfterWarmUp) {
  const auto slices = SyntheticSlices(4, 2500);
  ASSERT_GE(slices.size(), 12u);
  HoughDetector detector;
  std::vector<Object> out;
  out.reserve(64);
  detector.Detect(slices[0], out);
  std::size_t objects = 0;
  testing::AllocationCounter counter;
  for (std::size_t k = 1; k < 12; ++k) {
    detector.Detect(slices[k], out);
    objects += out.size();
  }
  EXPECT_EQ(counter.count(), 0u);
  EXPECT_GT(objects, 11u);  // the calls did work
}

TEST(HoughDetectorTest, AssignmentMatchesTheObjects) {
  const auto slices = SyntheticSlices(5, 2000);
  HoughDetector detector;
  std::vector<Object> out;
  detector.Detect(slices[5], out);
  ASSERT_GE(out.size(), 2u);
  const auto assigned = detector.assignment();
  ASSERT_EQ(assigned.size(), slices[5].size());
  std::vector<uint32_t> count(out.size(), 0);
  for (std::size_t i = 0; i < assigned.size(); ++i) {
    const int32_t k = assigned[i];
    ASSERT_GE(k, -1);
    ASSERT_LT(k, static_cast<int32_t>(out.size()));
    if (k < 0) continue;
    const Object& o = out[static_cast<std::size_t>(k)];
    const Event& e = slices[5][i];
    EXPECT_TRUE(e.x >= o.x_min && e.x <= o.x_max && e.y >= o.y_min && e.y <= o.y_max);
    ++count[static_cast<std::size_t>(k)];
  }
  for (std::size_t k = 0; k < out.size(); ++k) {
    EXPECT_EQ(count[k], out[k].event_count);
    if (k > 0) {
      EXPECT_LE(out[k].event_count, out[k - 1].event_count);  // largest first
    }
  }
  EXPECT_EQ(detector.counters().slices, 1u);
  EXPECT_EQ(detector.counters().objects, out.size());
}

TEST(HoughDetectorTest, NoiseAloneGivesNoObject) {
  // 10 ms of 5 Hz/pixel shot noise (the DAVIS240 at night before filtering): 2160 events.
  synth::Scene scene;
  scene.duration_us = 10000;
  synth::EventParams ep;
  ep.noise_rate_hz = 5.0;
  const auto data = synth::GenerateEvents(scene, ep, 8);
  ASSERT_GT(data.events.size(), 1900u);
  HoughDetector detector;
  std::vector<Object> out;
  detector.Detect(data.events, out);
  EXPECT_TRUE(out.empty());
  detector.Detect({}, out);
  EXPECT_TRUE(out.empty());
}

// With objects too small to keep (min_object_events out of reach) every round drops its plane:
// the search ends after max_dropped_in_a_row rounds.
TEST(HoughDetectorTest, DroppedRoundsInARowEndTheSearch) {
  std::vector<Event> ev;
  const double bars[6][3] = {{40, 40, 0},   {120, 40, 90}, {200, 40, 45},
                             {40, 130, 90}, {120, 130, 0}, {200, 130, 135}};
  for (const auto& b : bars) {
    const std::vector<Event> bar = Bar(b[0], b[1], b[2], 4, 30, 500, 10000);
    ev.insert(ev.end(), bar.begin(), bar.end());
  }
  std::sort(ev.begin(), ev.end(), [](const Event& a, const Event& b) { return a.t < b.t; });
  auto rounds = [&](int limit) {
    HoughDetector::Params p;
    p.min_object_events = 1000000;
    p.max_dropped_in_a_row = limit;
    HoughDetector detector(p);
    std::vector<Object> out;
    detector.Detect(ev, out);
    EXPECT_TRUE(out.empty());
    return detector.counters().rounds;
  };
  const uint64_t unlimited = rounds(1024);
  ASSERT_GT(unlimited, 3u) << "the case must drop several planes";
  EXPECT_EQ(rounds(1), 1u);
  EXPECT_EQ(rounds(3), 3u);
}

TEST(HoughDetectorTest, EventsOffTheSensorAreIgnored) {
  auto ev = Bar(120, 90, 0, 4, 40, 500, 10000);
  const std::size_t inside = ev.size();
  for (int i = 0; i < 50; ++i) ev.push_back({9999, static_cast<uint16_t>(240 + i), 10, true});
  HoughDetector detector;
  std::vector<Object> out;
  detector.Detect(ev, out);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(detector.counters().off_sensor, 50u);
  for (std::size_t i = inside; i < ev.size(); ++i) EXPECT_EQ(detector.assignment()[i], -1);
}

TEST(HoughDetectorTest, ValidateNamesTheField) {
  auto message = [](HoughDetector::Params p) {
    try {
      p.Validate();
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_EQ(message({}), "");
  struct Case {
    const char* field;
    void (*mutate)(HoughDetector::Params&);
  };
  const Case cases[] = {
      {"time_scale_px_per_ms", [](HoughDetector::Params& p) { p.time_scale_px_per_ms = 0; }},
      {"cell_px", [](HoughDetector::Params& p) { p.cell_px = 0; }},
      {"sample_radius_px", [](HoughDetector::Params& p) { p.sample_radius_px = 100; }},
      {"max_triples", [](HoughDetector::Params& p) { p.max_triples = 10; }},
      {"theta_bins", [](HoughDetector::Params& p) { p.theta_bins = 25; }},
      {"phi_bins", [](HoughDetector::Params& p) { p.phi_bins = 1; }},
      {"inlier_tol_px", [](HoughDetector::Params& p) { p.inlier_tol_px = -1; }},
      {"min_object_events", [](HoughDetector::Params& p) { p.min_object_events = 0; }},
      {"max_objects", [](HoughDetector::Params& p) { p.max_objects = 1000; }},
      {"merge_polarity_purity", [](HoughDetector::Params& p) { p.merge_polarity_purity = 0.4; }},
      {"flow_samples", [](HoughDetector::Params& p) { p.flow_samples = 1; }},
      {"max_dropped_in_a_row", [](HoughDetector::Params& p) { p.max_dropped_in_a_row = 0; }},
      {"resolution",
       [](HoughDetector::Params& p) {
         p.resolution = {0, 10};
       }},
  };
  for (const Case& c : cases) {
    HoughDetector::Params p;
    c.mutate(p);
    const std::string m = message(p);
    EXPECT_NE(m.find(std::string("HoughDetector::Params.") + c.field), std::string::npos) << m;
    EXPECT_THROW(HoughDetector{p}, Error);
  }
}

// --- The synthetic generator -------------------------------------------------------------------

TEST(SynthObjectsTest, SameSeedSameEventsAndTheyAreSortedOnTheSensor) {
  const synth::Scene scene = synth::RandomScene({}, 21);
  const auto a = synth::GenerateEvents(scene, {}, 21);
  const auto b = synth::GenerateEvents(synth::RandomScene({}, 21), {}, 21);
  EXPECT_EQ(a.events, b.events);
  EXPECT_EQ(a.labels, b.labels);
  const auto c = synth::GenerateEvents(scene, {}, 22);
  EXPECT_NE(a.events, c.events);
  ASSERT_EQ(a.labels.size(), a.events.size());
  for (std::size_t i = 0; i < a.events.size(); ++i) {
    const Event& e = a.events[i];
    ASSERT_TRUE(kDavis240.Contains(e));
    ASSERT_GE(e.t, 0);
    ASSERT_LT(e.t, scene.duration_us);
    if (i > 0) {
      ASSERT_LE(a.events[i - 1].t, e.t);
    }
  }
}

TEST(SynthObjectsTest, EventsComeFromTheMovingEdgesWithThePolarityOfTheContrast) {
  synth::Scene scene;
  synth::MovingObject o;  // a 21 x 31 px rectangle, brighter, moving +x at 600 px/s
  o.x0_px = 60;
  o.y0_px = 90;
  o.half_width_px = 10;
  o.half_height_px = 15;
  o.vx_px_s = 600;
  o.contrast = 1.0;
  scene.objects = {o};
  scene.duration_us = 100000;
  synth::EventParams ep;
  ep.noise_rate_hz = 0.0;
  ep.threshold_sigma = 0.0;
  ep.refractory_us = 0;
  const auto data = synth::GenerateEvents(scene, ep, 1);
  std::size_t leading_on = 0;
  std::size_t trailing_off = 0;
  for (std::size_t i = 0; i < data.events.size(); ++i) {
    const Event& e = data.events[i];
    ASSERT_EQ(data.labels[i], 0);
    const synth::ObjectState s = synth::StateAt(o, e.t);
    // Within half a blur (plus a pixel's rounding) of the true outline at the event's time.
    EXPECT_GE(e.x, s.x_min - 1.0);
    EXPECT_LE(e.x, s.x_max + 1.0);
    EXPECT_GE(e.y, s.y_min - 1.0);
    EXPECT_LE(e.y, s.y_max + 1.0);
    if (e.x > s.cx && e.on) ++leading_on;
    if (e.x < s.cx && !e.on) ++trailing_off;
  }
  // Each pixel the vertical edges cross changes by ln-contrast 1.0: 4 steps of 0.25 each; the
  // edges sweep 60 px over 31 rows (the horizontal edges slide along themselves: no events).
  const double expected = 2 * 4 * 31 * 60.0;
  EXPECT_NEAR(static_cast<double>(data.events.size()), expected, 0.1 * expected);
  EXPECT_GT(leading_on, data.events.size() * 49 / 100);
  EXPECT_GT(trailing_off, data.events.size() * 49 / 100);
}

TEST(SynthObjectsTest, ShotNoiseHasItsRateAndPolarityShare) {
  synth::Scene scene;  // no objects
  scene.duration_us = 500000;
  synth::EventParams ep;
  ep.noise_rate_hz = 2.0;
  const auto data = synth::GenerateEvents(scene, ep, 4);
  const double mean = 2.0 * 240 * 180 * 0.5;  // 43200
  EXPECT_NEAR(static_cast<double>(data.events.size()), mean, 5.0 * std::sqrt(mean));
  std::size_t on = 0;
  for (std::size_t i = 0; i < data.events.size(); ++i) {
    if (data.events[i].on) ++on;
    EXPECT_EQ(data.labels[i], synth::kNoiseLabel);
  }
  EXPECT_NEAR(static_cast<double>(on) / static_cast<double>(data.events.size()), 0.574, 0.01);
}

TEST(SynthObjectsTest, RandomScenesKeepTheirRanges) {
  synth::SceneParams p;
  for (uint64_t seed = 1; seed <= 30; ++seed) {
    const synth::Scene scene = synth::RandomScene(p, seed);
    ASSERT_GE(scene.objects.size(), 1u);
    ASSERT_LE(scene.objects.size(), static_cast<std::size_t>(p.max_objects));
    for (std::size_t i = 0; i < scene.objects.size(); ++i) {
      const auto& o = scene.objects[i];
      const double speed = std::hypot(o.vx_px_s, o.vy_px_s);
      EXPECT_GE(speed, p.min_speed_px_s - 1e-9);
      EXPECT_LE(speed, p.max_speed_px_s + 1e-9);
      EXPECT_GE(std::abs(o.contrast), p.min_abs_contrast);
      const synth::ObjectState mid = synth::StateAt(o, p.duration_us / 2);
      EXPECT_GE(mid.x_min, p.margin_px - 1e-9);
      EXPECT_LE(mid.x_max, 239 - p.margin_px + 1e-9);
      for (std::size_t j = 0; j < i; ++j) {
        const auto& q = scene.objects[j];
        EXPECT_GE(std::hypot(o.vx_px_s - q.vx_px_s, o.vy_px_s - q.vy_px_s),
                  p.min_velocity_separation_px_s);
      }
    }
  }
  p.max_objects = 1;
  EXPECT_THROW(synth::RandomScene(p, 1), Error);  // max_objects < min_objects
  synth::EventParams ep;
  ep.edge_blur_px = 0;
  try {
    ep.Validate();
    ADD_FAILURE();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("edge_blur_px"), std::string::npos);
  }
}

// --- The harness --------------------------------------------------------------------------------

TEST(DetectionEvalTest, FindsTheSyntheticObjectsWithAccurateVelocities) {
  eval::DetectionEvalParams p;
  p.scenes = 10;
  p.seed = 2024;
  const eval::DetectionReport r = eval::EvaluateDetection(p);
  eval::DetectionEvalParams literal = p;
  literal.scenes = 4;
  literal.detector.local_sampling = false;
  literal.detector.grow = false;
  literal.detector.merge_fragments = false;
  literal.detector.velocity = VelocityMethod::kPlaneNormal;
  const eval::DetectionReport lit = eval::EvaluateDetection(literal);
  const std::vector<std::pair<std::string, eval::DetectionReport>> rows = {{"default", r},
                                                                           {"literal", lit}};
  std::cout << eval::MarkdownTable(rows);
  ASSERT_GT(r.truth_objects, 200u);
  EXPECT_NEAR(static_cast<double>(r.events), r.events_per_slice * static_cast<double>(r.slices),
              1e-9 * static_cast<double>(r.events));
  // Measured (seed 2024, 10 scenes, 196 slices of ~2580 events): found 97.5 %, direction error
  // mean 1.85 deg (median 1.0), median speed error 1.4 %, centroid error median 0.5 px, 0.03
  // false detections per slice. The margins allow for small changes.
  EXPECT_GE(r.found_fraction, 0.95);
  EXPECT_LE(r.direction_error_mean_deg, 5.0);
  EXPECT_LE(r.direction_error_median_deg, 2.0);
  EXPECT_LE(r.speed_error_median_rel, 0.03);
  EXPECT_LE(r.centroid_error_median_px, 1.0);
  EXPECT_LE(r.false_per_slice, 0.1);
  // The literal transform (global triples, plane inliers, plane normal) is far worse.
  EXPECT_GT(lit.direction_error_mean_deg, 3.0 * r.direction_error_mean_deg);
  EXPECT_LT(lit.found_fraction, r.found_fraction);
}

TEST(DetectionEvalTest, MarkdownTableHasOneRowPerReport) {
  eval::DetectionReport r;
  r.scenes = 3;
  r.found_fraction = 0.5;
  const std::vector<std::pair<std::string, eval::DetectionReport>> rows = {{"a", r}, {"b", r}};
  const std::string table = eval::MarkdownTable(rows);
  EXPECT_EQ(std::count(table.begin(), table.end(), '\n'), 4);
  EXPECT_NE(table.find("| a | 3 |"), std::string::npos);
  EXPECT_NE(table.find("| 50.0 |"), std::string::npos);
  eval::DetectionEvalParams bad;
  bad.scenes = 0;
  EXPECT_THROW(eval::EvaluateDetection(bad), Error);
}

}  // namespace
}  // namespace noctua
