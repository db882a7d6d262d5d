#include "core/lc_harris.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <functional>
#include <map>
#include <string>

#include "core/check.hpp"
#include "core/io/event_reader.hpp"
#include "core/random.hpp"
#include "core/synth/polygons.hpp"
#include "tests/testing/alloc_counter.hpp"
#include "tests/testing/real_data.hpp"
#include "tools/eval/corner_eval.hpp"

namespace noctua {
namespace {

using Picture = std::array<const char*, 9>;

/// Fires the '#' pixels of a 9x9 picture centred on (cx, cy) in raster order, one microsecond
/// apart, then the centre ('@') last; returns the centre event.
Event FirePicture(const Picture& pic, int cx, int cy, bool on, std::vector<Event>& out,
                  int64_t& t) {
  Event centre{};
  for (int r = 0; r < 9; ++r) {
    for (int c = 0; c < 9; ++c) {
      const char ch = pic[static_cast<std::size_t>(r)][c];
      if (ch == '#') {
        out.push_back(
            {t++, static_cast<uint16_t>(cx - 4 + c), static_cast<uint16_t>(cy - 4 + r), on});
      } else if (ch == '@') {
        centre = {0, static_cast<uint16_t>(cx - 4 + c), static_cast<uint16_t>(cy - 4 + r), on};
      }
    }
  }
  centre.t = t++;
  out.push_back(centre);
  return centre;
}

int Marked(const Picture& pic) {
  int n = 0;
  for (const char* row : pic)
    n += static_cast<int>(std::count_if(row, row + 9, [](char c) { return c != '.'; }));
  return n;
}

bool At(const Picture& pic, int c, int r) {
  return c >= 0 && r >= 0 && c < 9 && r < 9 && pic[static_cast<std::size_t>(r)][c] != '.';
}

/// The paper's S computed directly from a picture: forward differences, sum|Ix| * sum|Iy|.
double LiteralReference(const Picture& pic) {
  int ix = 0;
  int iy = 0;
  for (int r = 0; r < 9; ++r) {
    for (int c = 0; c < 9; ++c) {
      if (c < 8) ix += At(pic, c, r) != At(pic, c + 1, r) ? 1 : 0;
      if (r < 8) iy += At(pic, c, r) != At(pic, c, r + 1) ? 1 : 0;
    }
  }
  return static_cast<double>(ix) * iy;
}

/// The corrected score computed directly from any binary patch: integer 2x2-block gradients,
/// the structure tensor summed, det - k trace^2; the transitions gate as documented.
double CorrectedReference(const BinaryPatch& p, double k, int max_transitions) {
  int transitions = 0;
  for (int r = 0; r < p.size; ++r) {
    for (int c = 0; c < p.size; ++c) {
      if (c + 1 < p.size) transitions += p.at(c, r) != p.at(c + 1, r) ? 1 : 0;
      if (r + 1 < p.size) transitions += p.at(c, r) != p.at(c, r + 1) ? 1 : 0;
    }
  }
  if (transitions > max_transitions) return kNoCornerScore;
  double sxx = 0;
  double syy = 0;
  double sxy = 0;
  for (int r = 0; r + 1 < p.size; ++r) {
    for (int c = 0; c + 1 < p.size; ++c) {
      const int a = p.at(c, r);
      const int b = p.at(c + 1, r);
      const int cc = p.at(c, r + 1);
      const int d = p.at(c + 1, r + 1);
      const int ix = b + d - a - cc;
      const int iy = cc + d - a - b;
      sxx += ix * ix;
      syy += iy * iy;
      sxy += ix * iy;
    }
  }
  return sxx * syy - sxy * sxy - k * (sxx + syy) * (sxx + syy);
}

// Pictures of 25 pixels with the event ('@') at the centre (4, 4).
// An L: two arms three pixels thick meeting at the top left; the event is on the inner elbow.
constexpr Picture kCorner = {".........",  //
                             ".........",  //
                             "..#######",  //
                             "..#######",  //
                             "..##@....",  //
                             "..###....",  //
                             "..###....",  //
                             "..##.....",  //
                             "........."};
// The apex of a 90 degree wedge.
constexpr Picture kWedge = {".........",  //
                            ".........",  //
                            ".........",  //
                            ".........",  //
                            "....@....",  //
                            "...###...",  //
                            "..#####..",  //
                            ".#######.",  //
                            "#########"};
// A straight horizontal edge: the band of the 25 newest pixels behind a vertical move.
constexpr Picture kHorizontal = {".........",  //
                                 ".........",  //
                                 ".........",  //
                                 ".........",  //
                                 "####@####",  //
                                 "#########",  //
                                 "#######..",  //
                                 ".........",  //
                                 "........."};
// A straight edge at 45 degrees (a staircase three pixels thick).
constexpr Picture kDiagonal = {"......###",  //
                               ".....###.",  //
                               "....###..",  //
                               "...###...",  //
                               "..##@....",  //
                               ".###.....",  //
                               "###......",  //
                               "##.......",  //
                               "##......."};

struct Scores {
  double literal;
  double corrected;
  double eharris;
};

Scores ScorePicture(const Picture& pic) {
  std::vector<Event> ev;
  int64_t t = 0;
  FirePicture(pic, 100, 80, true, ev, t);
  LcHarris literal(kDavis240);
  LcHarris corrected(kDavis240, LcHarris::CorrectedParams());
  EHarris eharris(kDavis240);
  Scores s{};
  for (const Event& e : ev) {
    s.literal = literal.Score(e);
    s.corrected = corrected.Score(e);
    s.eharris = eharris.Score(e);
  }
  return s;
}

TEST(LcHarrisTest, PicturesHaveTwentyFiveMarkedPixels) {
  for (const Picture* p : {&kCorner, &kWedge, &kHorizontal, &kDiagonal}) {
    EXPECT_EQ(Marked(*p), 25);
    EXPECT_EQ((*p)[4][4], '@');
  }
}

TEST(LcHarrisTest, IsolatedLCornerFires) {
  const Scores s = ScorePicture(kCorner);
  // By hand: sum|Ix| = 1 + 1 + 2 + 2 + 2 + 2 (rows 2..7) = 10; sum|Iy| = 7 (rows 1/2) + 4 (3/4)
  // + 1 (6/7) + 2 (7/8) = 14; S = 140.
  EXPECT_DOUBLE_EQ(s.literal, 140.0);
  EXPECT_DOUBLE_EQ(LiteralReference(kCorner), 140.0);
  EXPECT_GT(s.literal, LcHarris::kDefaultLiteralThreshold);
  EXPECT_GT(s.corrected, LcHarris::kDefaultCorrectedThreshold);
  // eHarris gives it a corner response (det > k trace^2), below its conservative default of 8.
  EXPECT_GT(s.eharris, 0.0);
}

TEST(LcHarrisTest, WedgeApexFiresForTheHarrisScores) {
  const Scores s = ScorePicture(kWedge);
  EXPECT_GT(s.corrected, LcHarris::kDefaultCorrectedThreshold);
  EXPECT_GT(s.eharris, EHarris::Params{}.threshold);
  // By hand: sum|Ix| = 2 + 2 + 2 + 2 = 8, sum|Iy| = 1 + 2 + 2 + 2 + 2 = 9: S = 72, below the
  // literal default and below the diagonal edge's S.
  EXPECT_DOUBLE_EQ(s.literal, 72.0);
  EXPECT_LT(s.literal, ScorePicture(kDiagonal).literal);
}

TEST(LcHarrisTest, StraightHorizontalEdgeDoesNotFire) {
  const Scores s = ScorePicture(kHorizontal);
  // sum|Ix| = 1 (the end of the short row), sum|Iy| = 9 + 2 + 7: S = 18.
  EXPECT_DOUBLE_EQ(s.literal, 18.0);
  EXPECT_LT(s.literal, LcHarris::kDefaultLiteralThreshold);
  EXPECT_LT(s.corrected, LcHarris::kDefaultCorrectedThreshold);
  EXPECT_LT(s.eharris, EHarris::Params{}.threshold);
}

TEST(LcHarrisTest, LiteralScoreFiresOnADiagonalEdgeTheCorrectedOneDoesNot) {
  // The paper's S multiplies the two gradient sums, both large on a 45 degree edge: it scores
  // this edge above the L-corner. The corrected tensor sees Ix and Iy correlated (rank one).
  const Scores s = ScorePicture(kDiagonal);
  // By hand: sum|Ix| = 1 + 2 * 5 + 1 + 1 + 1 = 14, sum|Iy| = 2 * 6 + 1 = 13: S = 182.
  EXPECT_DOUBLE_EQ(s.literal, 182.0);
  EXPECT_GT(s.literal, LcHarris::kDefaultLiteralThreshold);
  EXPECT_GT(s.literal, ScorePicture(kCorner).literal);
  EXPECT_LT(s.corrected, LcHarris::kDefaultCorrectedThreshold);
  EXPECT_LT(s.eharris, EHarris::Params{}.threshold);
}

TEST(LcHarrisTest, CornerAtSensorBorderOrWithTooFewPixelsHasNoScore) {
  LcHarris d(kDavis240);
  EHarris h(kDavis240);
  // Window off the sensor.
  EXPECT_EQ(d.Score({0, 3, 50, true}), kNoCornerScore);
  EXPECT_EQ(h.Score({0, 3, 50, true}), kNoCornerScore);
  EXPECT_EQ(d.Score({1, 236, 50, true}), kNoCornerScore);
  EXPECT_EQ(d.Score({2, 50, 176, true}), kNoCornerScore);
  // Out of the sensor altogether: ignored.
  EXPECT_EQ(d.Score({3, 240, 50, true}), kNoCornerScore);
  EXPECT_EQ(h.Score({3, 50, 180, true}), kNoCornerScore);
  // 24 pixels of the corner, then the 25th: only the 25th has a full patch.
  std::vector<Event> ev;
  int64_t t = 10;
  FirePicture(kCorner, 120, 90, false, ev, t);
  for (std::size_t i = 0; i + 1 < ev.size(); ++i) {
    // The i-th event's window holds at most i + 1 fired pixels of its polarity.
    EXPECT_EQ(d.Score(ev[i]), kNoCornerScore) << i;
  }
  EXPECT_NE(d.Score(ev.back()), kNoCornerScore);
}

TEST(LcHarrisTest, PolaritiesHaveSeparateSurfaces) {
  std::vector<Event> ev;
  int64_t t = 0;
  FirePicture(kCorner, 100, 80, false, ev, t);
  const Event on_centre{t, 100, 80, true};
  LcHarris split(kDavis240);
  for (const Event& e : ev) split.Score(e);
  EXPECT_EQ(split.Score(on_centre), kNoCornerScore);  // one ON pixel only
  LcHarris::Params joint;
  joint.per_polarity = false;
  LcHarris together(kDavis240, joint);
  for (const Event& e : ev) together.Score(e);
  EXPECT_DOUBLE_EQ(together.Score(on_centre), LiteralReference(kCorner));
}

/// Sorted random events: clustered walks (edges and corners of a sort) plus isolated noise.
std::vector<Event> RandomEvents(uint64_t seed, std::size_t n) {
  Rng rng(seed, "lc-harris-test");
  std::vector<Event> ev;
  int64_t t = 0;
  int cx = 120;
  int cy = 90;
  for (std::size_t i = 0; i < n; ++i) {
    t += static_cast<int64_t>(rng.Below(3));  // same-microsecond events too
    if (rng.Bernoulli(0.2)) {
      ev.push_back({t, static_cast<uint16_t>(rng.Below(240)), static_cast<uint16_t>(rng.Below(180)),
                    rng.Bernoulli(0.5)});
    } else {
      cx = std::clamp(cx + static_cast<int>(rng.Below(3)) - 1, 0, 239);
      cy = std::clamp(cy + static_cast<int>(rng.Below(3)) - 1, 0, 179);
      const int x = std::clamp(cx + static_cast<int>(rng.Below(7)) - 3, 0, 239);
      const int y = std::clamp(cy + static_cast<int>(rng.Below(3)) - 1, 0, 179);
      ev.push_back({t, static_cast<uint16_t>(x), static_cast<uint16_t>(y), rng.Bernoulli(0.7)});
    }
  }
  return ev;
}

/// The definition read directly: per polarity, the arrival order of each pixel's last event; the
/// patch marks the `recent` pixels of the window that fired last.
class ReferencePatches {
 public:
  explicit ReferencePatches(int window, int recent) : window_(window), recent_(recent) {}
  /// The patch of e after e, or size 0 when it has none.
  BinaryPatch Next(const Event& e) {
    auto& last = last_[e.on ? 1 : 0];
    last[{e.x, e.y}] = ++arrivals_;
    const int h = window_ / 2;
    BinaryPatch p;
    if (e.x < h || e.y < h || e.x >= 240 - h || e.y >= 180 - h) return p;
    std::vector<std::pair<uint64_t, std::pair<int, int>>> fired;
    for (int r = 0; r < window_; ++r) {
      for (int c = 0; c < window_; ++c) {
        const auto it = last.find({e.x - h + c, e.y - h + r});
        if (it != last.end()) fired.push_back({it->second, {c, r}});
      }
    }
    if (static_cast<int>(fired.size()) < recent_) return p;
    std::sort(fired.rbegin(), fired.rend());
    p.size = window_;
    for (int i = 0; i < recent_; ++i) {
      const auto [c, r] = fired[static_cast<std::size_t>(i)].second;
      p.rows[static_cast<std::size_t>(r)] =
          static_cast<uint16_t>(p.rows[static_cast<std::size_t>(r)] | (1u << c));
    }
    return p;
  }

 private:
  int window_;
  int recent_;
  uint64_t arrivals_ = 0;
  std::map<std::pair<int, int>, uint64_t> last_[2];
};

TEST(LcHarrisTest, PatchesMatchTheDefinitionForEveryWindowAndKernel) {
  const std::pair<int, int> cases[] = {{3, 4},  {5, 1},  {5, 12},  {7, 20}, {9, 1},
                                       {9, 25}, {9, 40}, {11, 25}, {11, 50}};
  for (const auto& [window, recent] : cases) {
    SCOPED_TRACE("window " + std::to_string(window) + " recent " + std::to_string(recent));
    const auto events = RandomEvents(static_cast<uint64_t>(window * 100 + recent), 6000);
    ReferencePatches reference(window, recent);
    LcHarris::Params p;
    p.window = window;
    p.recent = recent;
    LcHarris fast(kDavis240, p);
    p.kernel = LcKernelIsa::kPortable;
    LcHarris portable(kDavis240, p);
    ASSERT_EQ(portable.kernel(), LcKernelIsa::kPortable);
    ASSERT_NE(fast.kernel(), LcKernelIsa::kFastest);  // resolved to a build
    EHarris::Params hp;
    hp.window = std::max(window, 5);
    hp.recent = recent;
    EHarris eharris(kDavis240, hp);
    const bool check_eharris = window >= 5;
    std::size_t scored = 0;
    for (const Event& e : events) {
      const BinaryPatch want = reference.Next(e);
      const double a = fast.Score(e);
      const double b = portable.Score(e);
      const double c = eharris.Score(e);
      ASSERT_EQ(a, b);
      ASSERT_EQ(want.size == 0, a == kNoCornerScore);
      if (check_eharris) {
        ASSERT_EQ(want.size == 0, c == kNoCornerScore);
      }
      if (want.size == 0) continue;
      ++scored;
      ASSERT_EQ(fast.last_patch(), want);
      ASSERT_EQ(portable.last_patch(), want);
      if (check_eharris) {
        ASSERT_EQ(eharris.last_patch(), want);
      }
      ASSERT_EQ(want.count(), recent);
    }
    EXPECT_GT(scored, 1000u);
  }
}

// The AVX2 kernel answers a selection from the cells' ages (events since each fired), held in
// 16 bits, while its threshold is at most 32766 events old, and from the 32-bit arrival indices
// beyond; the portable kernel always from the indices. Events spread uniformly over the sensor put
// the 25th newest pixel of a 9x9 window about 27,000 events back (43,200 pixels x 2 polarities / 81
// x 25), so both sides of that boundary, and thresholds on it, occur often.
TEST(LcHarrisTest, KernelsAgreeWhenTheNewestPixelsAreOlderThanTheAgeRange) {
  constexpr int kWindow = 9;
  constexpr int kRecent = 25;
  constexpr int32_t kAgeRange = 32766;
  Rng rng(77, "lc-harris-age-range");
  std::vector<Event> events;
  int64_t t = 0;
  for (int i = 0; i < 150000; ++i) {
    t += static_cast<int64_t>(rng.Below(2));
    events.push_back({t, static_cast<uint16_t>(rng.Below(240)),
                      static_cast<uint16_t>(rng.Below(180)), rng.Bernoulli(0.5)});
  }
  if (LcHarris(kDavis240).kernel() == LcKernelIsa::kPortable) {
    GTEST_SKIP() << "this CPU runs only the portable kernel: nothing to compare it with";
  }
  std::vector<LcHarris> detectors;
  for (const LcScore score : {LcScore::kPaperLiteral, LcScore::kCorrected}) {
    for (const LcKernelIsa isa : {LcKernelIsa::kFastest, LcKernelIsa::kPortable}) {
      LcHarris::Params p;
      p.score = score;
      p.kernel = isa;
      detectors.emplace_back(kDavis240, p);
    }
  }
  // The age of each scored event's selection threshold, from the pixels' arrivals directly.
  std::vector<int64_t> arrival(2 * 240 * 180, 0);
  std::vector<int64_t> window;
  std::size_t old = 0;
  std::size_t young = 0;
  std::size_t on_the_boundary = 0;
  for (std::size_t i = 0; i < events.size(); ++i) {
    const Event& e = events[i];
    const auto index = static_cast<int64_t>(i) + 1;
    const std::size_t plane = e.on ? 240 * 180 : 0;
    arrival[plane + e.y * 240u + e.x] = index;
    double scores[4];
    for (std::size_t d = 0; d < detectors.size(); ++d) scores[d] = detectors[d].Score(e);
    ASSERT_EQ(scores[1], scores[0]) << "event " << i;
    ASSERT_EQ(scores[3], scores[2]) << "event " << i;
    ASSERT_EQ(detectors[1].last_patch(), detectors[0].last_patch()) << "event " << i;
    ASSERT_EQ(detectors[3].last_patch(), detectors[2].last_patch()) << "event " << i;
    if (scores[0] == kNoCornerScore) continue;
    window.clear();
    for (int r = -kWindow / 2; r <= kWindow / 2; ++r) {
      for (int c = -kWindow / 2; c <= kWindow / 2; ++c) {
        const int64_t a = arrival[plane + static_cast<std::size_t>(e.y + r) * 240u +
                                  static_cast<std::size_t>(e.x + c)];
        if (a > 0) window.push_back(a);
      }
    }
    ASSERT_GE(window.size(), static_cast<std::size_t>(kRecent));
    std::nth_element(window.begin(), window.begin() + (kRecent - 1), window.end(),
                     std::greater<>());
    const int64_t age = index - window[kRecent - 1];
    if (age > kAgeRange) ++old;
    if (age <= kAgeRange) ++young;
    if (age >= kAgeRange - 200 && age <= kAgeRange + 200) ++on_the_boundary;
  }
  EXPECT_GT(old, 5000u);
  EXPECT_GT(young, 5000u);
  EXPECT_GT(on_the_boundary, 100u);
}

TEST(LcHarrisTest, ScoresMatchDirectComputationOnRandomPatches) {
  const auto events = RandomEvents(5, 30000);
  LcHarris literal(kDavis240);
  LcHarris corrected(kDavis240, LcHarris::CorrectedParams());
  const LcHarris::Params cp = LcHarris::CorrectedParams();
  std::size_t gated = 0;
  std::size_t compared = 0;
  for (const Event& e : events) {
    const double s = literal.Score(e);
    const double r = corrected.Score(e);
    if (s == kNoCornerScore) continue;
    const BinaryPatch p = literal.last_patch();
    ASSERT_EQ(corrected.last_patch(), p);
    Picture pic{};
    std::array<std::string, 9> rows;
    for (int row = 0; row < 9; ++row) {
      for (int c = 0; c < 9; ++c) rows[static_cast<std::size_t>(row)] += p.at(c, row) ? '#' : '.';
      pic[static_cast<std::size_t>(row)] = rows[static_cast<std::size_t>(row)].c_str();
    }
    ASSERT_DOUBLE_EQ(s, LiteralReference(pic));
    const double want = CorrectedReference(p, cp.corrected_k, cp.corrected_max_transitions);
    ASSERT_DOUBLE_EQ(r, want);
    gated += want == kNoCornerScore ? 1 : 0;
    ++compared;
  }
  EXPECT_GT(compared, 10000u);
  EXPECT_GT(gated, 100u);  // the random noise exercises the scattered-patch gate
  EXPECT_LT(gated, compared);
}

template <class Detector>
std::vector<Event> RunInBatches(Detector& d, const std::vector<Event>& ev, uint64_t seed) {
  Rng rng(seed, "batches");
  std::vector<Event> out;
  std::size_t i = 0;
  while (i < ev.size()) {
    const std::size_t n = std::min<std::size_t>(ev.size() - i, rng.Below(700));
    d.Process(EventSpan(ev).subspan(i, n), out);
    i += n;
  }
  return out;
}

double ThresholdOf(const LcHarris& d) { return d.threshold(); }
double ThresholdOf(const EHarris& d) { return d.params().threshold; }

template <class Detector, class Params>
void CheckStageProperties(const Params& params, const std::vector<Event>& ev) {
  Detector whole(kDavis240, params);
  std::vector<Event> out;
  whole.Process(ev, out);
  ASSERT_GT(out.size(), 50u);
  ASSERT_LT(out.size(), ev.size());
  EXPECT_EQ(whole.counters().events_in, ev.size());
  EXPECT_EQ(whole.counters().events_out, out.size());
  // Output does not depend on how the input is split.
  Detector split(kDavis240, params);
  EXPECT_EQ(RunInBatches(split, ev, 3), out);
  // A subsequence of the input, hence sorted.
  std::size_t j = 0;
  for (const Event& e : ev) {
    if (j < out.size() && out[j] == e) ++j;
  }
  EXPECT_EQ(j, out.size());
  EXPECT_TRUE(std::is_sorted(out.begin(), out.end(),
                             [](const Event& a, const Event& b) { return a.t < b.t; }));
  // Reset forgets everything.
  std::vector<Event> again;
  whole.Reset();
  EXPECT_EQ(whole.counters().events_in, 0u);
  whole.Process(ev, again);
  EXPECT_EQ(again, out);
  // IsCorner agrees with Process, and ScoreAll with the threshold.
  Detector single(kDavis240, params);
  Detector scorer(kDavis240, params);
  std::vector<double> scores;
  scorer.ScoreAll(ev, scores);
  ASSERT_EQ(scores.size(), ev.size());
  std::vector<Event> one_by_one;
  std::vector<Event> above;
  for (std::size_t i = 0; i < ev.size(); ++i) {
    if (single.IsCorner(ev[i])) one_by_one.push_back(ev[i]);
    if (scores[i] > ThresholdOf(scorer)) above.push_back(ev[i]);
  }
  EXPECT_EQ(one_by_one, out);
  EXPECT_EQ(above, out);
  EXPECT_EQ(scorer.counters().events_out, out.size());
}

std::vector<Event> PolygonEvents(uint64_t seed) {
  synth::PolygonSceneParams sp;
  sp.duration_s = 0.25;
  synth::PolygonEventParams ep;
  ep.noise_rate_hz = 0.5;
  return synth::GeneratePolygonEvents(synth::RandomPolygonScene(sp, seed), ep);
}

TEST(LcHarrisTest, StagePropertiesOnPolygons) {
  const auto ev = PolygonEvents(21);
  CheckStageProperties<LcHarris>(LcHarris::Params{}, ev);
  CheckStageProperties<LcHarris>(LcHarris::CorrectedParams(), ev);
  CheckStageProperties<EHarris>(EHarris::Params{}, ev);
}

TEST(LcHarrisTest, NoAllocationPerEvent) {
  const auto ev = PolygonEvents(22);
  LcHarris literal(kDavis240);
  LcHarris corrected(kDavis240, LcHarris::CorrectedParams());
  EHarris eharris(kDavis240);
  std::vector<Event> out;
  out.reserve(ev.size());
  std::vector<double> scores(ev.size());
  {
    testing::AllocationCounter count;
    literal.Process(ev, out);
    corrected.Process(ev, out);
    eharris.Process(ev, out);
    corrected.ScoreAll(ev, scores);
    for (const Event& e : ev) literal.IsCorner(e);
    EXPECT_EQ(count.count(), 0u);
  }
  EXPECT_GT(out.size(), 0u);
}

TEST(LcHarrisTest, CompactingStampsChangesNothing) {
  const auto ev = RandomEvents(9, 12000);
  for (const LcHarris::Params& p : {LcHarris::Params{}, LcHarris::CorrectedParams()}) {
    LcHarris plain(kDavis240, p);
    LcHarris compacted(kDavis240, p);
    std::vector<Event> a;
    std::vector<Event> b;
    plain.Process(ev, a);
    const std::size_t half = ev.size() / 2;
    compacted.Process(EventSpan(ev).first(half), b);
    compacted.CompactStamps();
    compacted.Process(EventSpan(ev).subspan(half, 1000), b);
    compacted.CompactStamps();
    compacted.CompactStamps();
    compacted.Process(EventSpan(ev).subspan(half + 1000), b);
    EXPECT_EQ(a, b);
    EXPECT_EQ(plain.last_patch(), compacted.last_patch());
  }
}

TEST(LcHarrisTest, BadParametersNameTheField) {
  const auto message = [](auto&& make) {
    try {
      make();
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  LcHarris::Params p;
  p.window = 8;
  EXPECT_NE(message([&] { LcHarris(kDavis240, p); }).find("lc_harris.window"), std::string::npos);
  p = {};
  p.recent = 82;
  EXPECT_NE(message([&] { LcHarris(kDavis240, p); }).find("lc_harris.recent"), std::string::npos);
  p = {};
  p.corrected_k = 0.3;
  EXPECT_NE(message([&] { LcHarris(kDavis240, p); }).find("corrected_k"), std::string::npos);
  p = {};
  p.threshold = std::numeric_limits<double>::quiet_NaN();
  EXPECT_NE(message([&] { LcHarris(kDavis240, p); }).find("lc_harris.threshold"),
            std::string::npos);
  EXPECT_NE(message([&] { LcHarris(Resolution{0, 10}); }).find("sensor size"), std::string::npos);
  EHarris::Params h;
  h.sobel = 11;
  EXPECT_NE(message([&] { EHarris(kDavis240, h); }).find("eharris.sobel"), std::string::npos);
  h = {};
  h.sigma = 0.0;
  EXPECT_NE(message([&] { EHarris(kDavis240, h); }).find("eharris.sigma"), std::string::npos);
}

TEST(LcHarrisTest, ThresholdDefaultsFollowTheScore) {
  EXPECT_EQ(LcHarris::Params{}.EffectiveThreshold(), LcHarris::kDefaultLiteralThreshold);
  EXPECT_EQ(LcHarris::CorrectedParams().EffectiveThreshold(), LcHarris::kDefaultCorrectedThreshold);
  LcHarris::Params p;
  p.threshold = 5.0;
  EXPECT_EQ(LcHarris(kDavis240, p).threshold(), 5.0);
}

// Measured on the default harness (4 scenes, seeds 1..4, no noise; see tools/eval/corner_eval):
// corrected P 0.93 R 0.79, eHarris (threshold 8) P 0.99 R 0.59, literal P 0.24 R 0.85.
// The bounds are those figures less 0.05, and the comparisons the findings they support.
TEST(CornerHarnessTest, PrecisionAndRecallOnPolygons) {
  eval::CornerEvalOptions o;
  o.scenes = 4;
  const eval::CornerEvalResult r = eval::EvaluateSyntheticCorners(o);
  ASSERT_EQ(r.curves.size(), 3u);
  const eval::CornerCurve& literal = r.curves[0];
  const eval::CornerCurve& corrected = r.curves[1];
  const eval::CornerCurve& eharris = r.curves[2];
  EXPECT_EQ(literal.detector, "lc-harris paper");
  EXPECT_GT(r.vertex_windows, 500u);
  EXPECT_GE(corrected.at_default.precision(), 0.88);
  EXPECT_GE(corrected.at_default.recall(), 0.74);
  EXPECT_GE(eharris.at_default.precision(), 0.94);
  EXPECT_GE(eharris.at_default.recall(), 0.53);
  EXPECT_GE(literal.at_default.recall(), 0.80);
  EXPECT_LE(literal.at_default.precision(), 0.35);
  // The corrected score is far more precise than the literal one at any threshold swept.
  for (const eval::CornerPoint& p : literal.points) {
    EXPECT_LT(p.f1(), corrected.BestF1().f1() - 0.3) << p.threshold;
  }
  EXPECT_NE(r.markdown.find("| lc-harris corrected |"), std::string::npos);
}

TEST(CornerHarnessTest, RecordingCountsOnShapesRotation) {
  Resolution res;
  const auto ev = io::ReadAllEvents(
      testing::RealData("davis240c_ecd_rotation_chunks/shapes_rotation/events.txt"), {}, &res);
  const eval::CornerEvalOptions options;
  const eval::RecordingCornerResult r =
      eval::EvaluateRecordingCorners(ev, res, "shapes_rotation", options);
  ASSERT_EQ(r.rows.size(), 3u);
  // The README: 20000 events over 98.6 ms.
  EXPECT_EQ(r.rows[0].events, 20000u);
  EXPECT_NEAR(r.duration_s, 0.0986, 0.0005);
  for (const auto& row : r.rows) {
    EXPECT_GT(row.corners, 0u) << row.detector;
    EXPECT_LT(row.corner_fraction, 0.8) << row.detector;
    EXPECT_NEAR(row.corners_per_s, static_cast<double>(row.corners) / r.duration_s, 1e-6);
  }
  EXPECT_NE(r.markdown.find("No ground truth"), std::string::npos);
}

}  // namespace
}  // namespace noctua
