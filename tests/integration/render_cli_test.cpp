// `noctua render` end to end: the files it writes, read back by the project's readers and by
// `noctua process`; determinism across processes; bad input.

#include <gtest/gtest.h>

#include <algorithm>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <string>

#include "core/io/event_reader.hpp"
#include "core/io/frames.hpp"
#include "tests/testing/cli.hpp"
#include "tests/testing/io_helpers.hpp"

namespace noctua {
namespace {

namespace fs = std::filesystem;
const fs::path kScenarios = NOCTUA_SCENARIOS_DIR;

testing::CliRun Noctua(const std::string& args) { return testing::RunCli(NOCTUA_BINARY, args); }

using testing::Slurp;

/// The first 0.305 s of the default CPNA case at 40 km/h (the pedestrian still far ahead), at
/// most 400 renders per second, so that a run takes a few seconds even under sanitizers.
std::string ShortCpna(const fs::path& out, const std::string& extra = "") {
  return "render " + (kScenarios / "ncap/cpna.yaml").string() +
         " --set sim.duration_s=0.305 --set sensor.sampling.max_rate_hz=400 --quiet --out " +
         out.string() + " " + extra;
}

class RenderCliTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    h5_ = new fs::path(testing::FreshTempDir("render-h5"));
    run_ = new testing::CliRun(Noctua(ShortCpna(*h5_)));
  }
  static void TearDownTestSuite() {
    delete h5_;
    delete run_;
  }
  static fs::path* h5_;
  static testing::CliRun* run_;
};
fs::path* RenderCliTest::h5_ = nullptr;
testing::CliRun* RenderCliTest::run_ = nullptr;

TEST_F(RenderCliTest, WritesEventsLabelsFramesGroundTruthAndSummary) {
  ASSERT_EQ(run_->exit_code, 0) << run_->output;
  const fs::path& out = *h5_;
  for (const char* f : {"events.h5", "frames.h5", "ground_truth.jsonl", "run.json",
                        "trajectory.csv", "summary.json"}) {
    EXPECT_TRUE(fs::exists(out / f)) << f;
  }
  // No temporaries left behind.
  for (const auto& entry : fs::directory_iterator(out)) {
    EXPECT_EQ(entry.path().string().find("partial"), std::string::npos) << entry.path();
  }
  const auto summary = nlohmann::json::parse(Slurp(out / "summary.json"));
  EXPECT_EQ(summary["schema"], "noctua/render/1");
  EXPECT_NEAR(summary["sim_time_s"].get<double>(), 0.305, 1e-9);

  Resolution res;
  const std::vector<Event> events = io::ReadAllEvents(out / "events.h5", {}, &res);
  EXPECT_EQ(res, (Resolution{240, 180}));
  ASSERT_FALSE(events.empty());
  EXPECT_EQ(summary["events"].get<std::size_t>(), events.size());
  EXPECT_TRUE(std::is_sorted(events.begin(), events.end(),
                             [](const Event& a, const Event& b) { return a.t < b.t; }));
  EXPECT_GE(events.front().t, 0);
  // The events cover the whole run, past the last ground-truth time (300 ms); latency and
  // readout may carry a little past its end.
  EXPECT_GE(events.back().t, 302'000);
  EXPECT_LE(events.back().t, 305'000 + 1'000);

  // One label per event; the label counts are the summary's; sources are 0..3 and signal
  // events from the pedestrian carry its object id 1 while noise carries none.
  const io::EventLabelColumns labels = io::ReadEventLabels(out / "events.h5");
  ASSERT_EQ(labels.source.size(), events.size());
  ASSERT_EQ(labels.object.size(), events.size());
  std::array<std::size_t, 4> counts{};
  for (std::size_t i = 0; i < events.size(); ++i) {
    ASSERT_LT(labels.source[i], 4);
    ++counts[labels.source[i]];
    if (labels.source[i] != 0) {
      EXPECT_EQ(labels.object[i], 0) << i;
    }
  }
  EXPECT_EQ(counts[0], summary["by_label"]["signal"]["events"].get<std::size_t>());
  EXPECT_EQ(counts[1], summary["by_label"]["shot"]["events"].get<std::size_t>());
  EXPECT_EQ(counts[2], summary["by_label"]["leak"]["events"].get<std::size_t>());
  EXPECT_EQ(counts[3], summary["by_label"]["hot"]["events"].get<std::size_t>());
  // A car at 40 km/h sees its road move: signal events; the night sensor adds shot noise.
  EXPECT_GT(counts[0], 1000u);
  EXPECT_GT(counts[1], 100u);

  // Frames at 30 Hz with 20 ms exposures: those whose window ends by 0.305 s.
  const io::FrameFile frames = io::ReadFrames(out / "frames.h5");
  EXPECT_EQ(frames.resolution, (Resolution{240, 180}));
  ASSERT_EQ(frames.frames.size(), summary["frames"].get<std::size_t>());
  EXPECT_GE(frames.frames.size(), 8u);
  EXPECT_LE(frames.frames.size(), 10u);
  for (std::size_t k = 0; k < frames.frames.size(); ++k) {
    EXPECT_NEAR(static_cast<double>(frames.frames[k].t_end_us - frames.frames[k].t_start_us),
                20'000.0, 1.0);
  }

  // Ground truth at 100 Hz: 31 rows (0 .. 300 ms), the pedestrian in view ahead of the car.
  std::ifstream gt(out / "ground_truth.jsonl");
  std::vector<nlohmann::json> rows;
  for (std::string line; std::getline(gt, line);) rows.push_back(nlohmann::json::parse(line));
  ASSERT_EQ(rows.size(), 31u);
  for (std::size_t k = 0; k < rows.size(); ++k) {
    EXPECT_EQ(rows[k]["t_us"].get<int64_t>(), static_cast<int64_t>(k) * 10'000);
  }
  const nlohmann::json& ped = rows.front()["actors"][0];
  EXPECT_EQ(ped["id"], "ped");
  EXPECT_EQ(ped["object"], 1);
  ASSERT_FALSE(ped["visible_box"].is_null());
  ASSERT_FALSE(ped["projected_box"].is_null());
  // The pixels seen lie inside the projected box (rounded out to whole pixels).
  for (std::size_t k = 0; k < 2; ++k) {
    EXPECT_GE(ped["visible_box"][k].get<double>(),
              std::floor(ped["projected_box"][k].get<double>()));
    EXPECT_LE(ped["visible_box"][k + 2].get<double>(),
              std::ceil(ped["projected_box"][k + 2].get<double>()));
  }
  EXPECT_GT(ped["visible_pixels"].get<int>(), 0);
}

TEST_F(RenderCliTest, ProcessReadsTheRenderedEventsUnchanged) {
  ASSERT_EQ(run_->exit_code, 0) << run_->output;
  const fs::path out = testing::FreshTempDir("render-process");
  const auto process =
      Noctua("process " + (*h5_ / "events.h5").string() + " --out " + out.string() + " --quiet");
  ASSERT_EQ(process.exit_code, 0) << process.output;
  const auto summary = nlohmann::json::parse(Slurp(out / "summary.json"));
  const auto rendered = nlohmann::json::parse(Slurp(*h5_ / "summary.json"));
  EXPECT_EQ(summary["events_in"], rendered["events"]);
  EXPECT_EQ(summary["format"], "h5");
}

TEST_F(RenderCliTest, SameSeedGivesIdenticalFilesAnotherSeedDiffers) {
  ASSERT_EQ(run_->exit_code, 0) << run_->output;
  const fs::path again = testing::FreshTempDir("render-again");
  const auto run = Noctua(ShortCpna(again));
  ASSERT_EQ(run.exit_code, 0) << run.output;
  for (const char* f : {"events.h5", "frames.h5", "ground_truth.jsonl", "run.json"}) {
    EXPECT_TRUE(Slurp(*h5_ / f) == Slurp(again / f)) << f;
  }
  const fs::path other = testing::FreshTempDir("render-other-seed");
  const auto run2 = Noctua(ShortCpna(other, "--seed 7"));
  ASSERT_EQ(run2.exit_code, 0) << run2.output;
  EXPECT_FALSE(Slurp(*h5_ / "events.h5") == Slurp(other / "events.h5"));
  EXPECT_FALSE(Slurp(*h5_ / "frames.h5") == Slurp(other / "frames.h5"));
}

TEST_F(RenderCliTest, TextAndAedat4CarryTheSameEventsAsHdf5) {
  ASSERT_EQ(run_->exit_code, 0) << run_->output;
  const std::vector<Event> h5 = io::ReadAllEvents(*h5_ / "events.h5");
  const io::EventLabelColumns labels = io::ReadEventLabels(*h5_ / "events.h5");
  const fs::path txt = testing::FreshTempDir("render-txt");
  const auto run = Noctua(ShortCpna(txt, "--format txt"));
  ASSERT_EQ(run.exit_code, 0) << run.output;
  io::ReaderOptions options;
  options.resolution = Resolution{240, 180};
  EXPECT_TRUE(io::ReadAllEvents(txt / "events.txt", options) == h5);
  // The labels beside the text file, one line per event.
  std::ifstream csv(txt / "labels.csv");
  std::string line;
  std::getline(csv, line);
  EXPECT_EQ(line, "source,object");
  std::size_t i = 0;
  for (; std::getline(csv, line); ++i) {
    ASSERT_LT(i, labels.source.size());
    ASSERT_EQ(line, std::to_string(labels.source[i]) + "," + std::to_string(labels.object[i]));
  }
  EXPECT_EQ(i, labels.source.size());

  const fs::path aedat = testing::FreshTempDir("render-aedat4");
  const auto run2 = Noctua(ShortCpna(aedat, "--format aedat4"));
  ASSERT_EQ(run2.exit_code, 0) << run2.output;
  EXPECT_TRUE(io::ReadAllEvents(aedat / "events.aedat4") == h5);
}

// The sensor's supersampling reaches the renderer: summary.json says so and the events
// differ from the centre-sampled run's (an edge now ramps across each pixel).
TEST_F(RenderCliTest, SupersamplingReachesTheRenderer) {
  ASSERT_EQ(run_->exit_code, 0) << run_->output;
  const fs::path out = testing::FreshTempDir("render-supersample");
  const auto run = Noctua(ShortCpna(out, "--set sensor.sampling.supersample=2"));
  ASSERT_EQ(run.exit_code, 0) << run.output;
  const nlohmann::json plain = nlohmann::json::parse(Slurp(*h5_ / "summary.json"));
  const nlohmann::json area = nlohmann::json::parse(Slurp(out / "summary.json"));
  EXPECT_EQ(plain["sensor"]["sampling"]["supersample"], 1);
  EXPECT_EQ(area["sensor"]["sampling"]["supersample"], 2);
  const std::vector<Event> a = io::ReadAllEvents(*h5_ / "events.h5");
  const std::vector<Event> b = io::ReadAllEvents(out / "events.h5");
  EXPECT_FALSE(a.empty());
  EXPECT_FALSE(b.empty());
  EXPECT_FALSE(a == b);
}

TEST(RenderCliOutputs, ARunReplacesTheFolderOfAnEarlierOneWhole) {
  const fs::path out = testing::FreshTempDir("render-replace");
  ASSERT_EQ(Noctua(ShortCpna(out, "--set sensor.aps.enabled=false")).exit_code, 0);
  EXPECT_TRUE(fs::exists(out / "events.h5"));
  EXPECT_FALSE(fs::exists(out / "frames.h5"));
  const auto run = Noctua(ShortCpna(out, "--format txt"));
  ASSERT_EQ(run.exit_code, 0) << run.output;
  // The earlier run's events.h5 would no longer match the summary: it is gone.
  EXPECT_FALSE(fs::exists(out / "events.h5"));
  for (const char* f : {"events.txt", "labels.csv", "frames.h5", "summary.json"}) {
    EXPECT_TRUE(fs::exists(out / f)) << f;
  }
  for (const auto& entry : fs::directory_iterator(out)) {
    EXPECT_EQ(entry.path().filename().string().find(".partial"), std::string::npos) << entry.path();
  }
}

TEST(RenderCliErrors, BadInputExitsTwoWithAPositionedMessage) {
  const fs::path out = testing::FreshTempDir("render-bad");
  const auto format = Noctua(ShortCpna(out, "--format png"));
  EXPECT_EQ(format.exit_code, 2);
  EXPECT_NE(format.output.find("--format: expected h5, txt or aedat4, got 'png'"),
            std::string::npos)
      << format.output;

  const auto field = Noctua(ShortCpna(out, "--set sensor.emulator.threshold_onn=0.3"));
  EXPECT_EQ(field.exit_code, 2);
  EXPECT_NE(field.output.find("sensor.emulator.threshold_onn: unknown sensor field"),
            std::string::npos)
      << field.output;

  const auto value = Noctua(ShortCpna(out, "--set sensor.emulator.threshold_on=-1"));
  EXPECT_EQ(value.exit_code, 2);
  EXPECT_NE(value.output.find("sensor.emulator.threshold_on: expected > 0"), std::string::npos)
      << value.output;
  // Nothing was written for the failed runs.
  EXPECT_FALSE(fs::exists(out / "events.h5"));
  // `noctua run` does not use the sensor, but checks it all the same.
  const auto run = Noctua("run " + (kScenarios / "ncap/cpna.yaml").string() +
                          " --set sensor.aps.bits=2.5 --out " + out.string());
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.output.find("sensor.aps.bits: expected an integer, got 2.5"), std::string::npos)
      << run.output;
}

}  // namespace
}  // namespace noctua
