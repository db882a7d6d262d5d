// `noctua process` end to end: the real binary on a real recording, its files read back.

#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "core/io/event_reader.hpp"
#include "tests/testing/cli.hpp"
#include "tests/testing/real_data.hpp"

namespace noctua {
namespace {

namespace fs = std::filesystem;

testing::CliRun Noctua(const std::string& args) { return testing::RunCli(NOCTUA_BINARY, args); }

fs::path Out(const std::string& name) { return testing::FreshTempDir(name); }

std::vector<std::string> Lines(const fs::path& path) {
  std::ifstream in(path);
  std::vector<std::string> lines;
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  return lines;
}

TEST(ProcessCliTest, WritesConsistentOutputs) {
  const fs::path input =
      testing::RealData("davis240c_ecd_rotation_chunks/dynamic_rotation/events.txt");
  const fs::path out = Out("process-dynamic");
  const testing::CliRun run =
      Noctua("process " + input.string() + " --out " + out.string() + " --quiet");
  ASSERT_EQ(run.exit_code, 0) << run.output;

  std::ifstream summary_file(out / "summary.json");
  const auto summary = nlohmann::json::parse(summary_file);
  EXPECT_EQ(summary["events_in"], 30000);
  EXPECT_EQ(summary["format"], "text");
  EXPECT_EQ(summary["sensor"]["width"], 240);
  const uint64_t kept = summary["events_kept_by_filter"];
  EXPECT_GT(kept, 1000u);
  EXPECT_LT(kept, 30000u);
  EXPECT_EQ(summary["stages"]["filter"]["events_in"], 30000);
  EXPECT_EQ(summary["stages"]["filter"]["events_out"], kept);
  EXPECT_GT(summary["stages"]["filter"]["events_per_second"].get<double>(), 0.0);
  EXPECT_EQ(summary["params"]["filter"]["window"], 9);

  // One detections line per slice; the slices hold exactly the filtered events, in time order.
  const auto lines = Lines(out / "detections.jsonl");
  ASSERT_EQ(lines.size(), summary["slices"].get<std::size_t>());
  uint64_t sliced = 0;
  uint64_t slice_corners = 0;
  uint64_t objects = 0;
  int64_t previous_end = INT64_MIN;
  for (const auto& line : lines) {
    const auto slice = nlohmann::json::parse(line);
    sliced += slice["events"].get<uint64_t>();
    slice_corners += slice["corners"].get<uint64_t>();
    EXPECT_LE(slice["corners"].get<uint64_t>(), slice["events"].get<uint64_t>());
    objects += slice["objects"].size();
    EXPECT_GE(slice["t_begin_us"].get<int64_t>(), previous_end);
    EXPECT_GE(slice["t_end_us"].get<int64_t>(), slice["t_begin_us"].get<int64_t>());
    previous_end = slice["t_end_us"];
    for (const auto& o : slice["objects"]) {
      const auto& box = o["bbox"];
      EXPECT_LE(box[0].get<int>(), box[2].get<int>());
      EXPECT_LT(box[2].get<int>(), 240);
      EXPECT_GE(o["centroid"][0].get<double>(), box[0].get<double>());
      EXPECT_LE(o["centroid"][0].get<double>(), box[2].get<double>());
    }
  }
  EXPECT_EQ(sliced, kept);
  EXPECT_EQ(objects, summary["objects"].get<uint64_t>());
  EXPECT_GT(objects, 0u) << "a seated person moving in an office: the detector must find something";

  // The corner events are a readable event file, a subset of the input in time order.
  const auto corners = io::ReadAllEvents(out / "corners.txt");
  EXPECT_EQ(corners.size(), summary["corners"].get<std::size_t>());
  EXPECT_EQ(slice_corners, corners.size()) << "every corner event belongs to exactly one slice";
  EXPECT_TRUE(std::is_sorted(corners.begin(), corners.end(),
                             [](const Event& a, const Event& b) { return a.t < b.t; }));

  // The panels show one slice: its events and corners as its detections line counts them, and
  // the raw events over its time.
  const auto& panel = summary["panel"];
  ASSERT_TRUE(panel["slice"].is_number()) << summary.dump();
  const auto shown = nlohmann::json::parse(lines.at(panel["slice"].get<std::size_t>()));
  EXPECT_EQ(shown["slice"], panel["slice"]);
  EXPECT_EQ(panel["filtered_events"], shown["events"]);
  EXPECT_EQ(panel["corner_events"], shown["corners"]);
  EXPECT_EQ(panel["objects"], shown["objects"].size());
  EXPECT_EQ(summary["panel_window_us"][0], shown["t_begin_us"]);
  EXPECT_GE(panel["raw_events"].get<uint64_t>(), panel["filtered_events"].get<uint64_t>());

  // panels.png: a PNG with four 480 x 360 panels side by side and a caption strip.
  std::ifstream png(out / "panels.png", std::ios::binary);
  unsigned char header[24] = {};
  png.read(reinterpret_cast<char*>(header), sizeof header);
  ASSERT_TRUE(png.good());
  EXPECT_EQ(std::string(reinterpret_cast<char*>(header) + 1, 3), "PNG");
  const auto be32 = [&](int at) {
    return (uint32_t{header[at]} << 24) | (uint32_t{header[at + 1]} << 16) |
           (uint32_t{header[at + 2]} << 8) | uint32_t{header[at + 3]};
  };
  EXPECT_EQ(be32(16), 4u * 480u);
  EXPECT_EQ(be32(20), 360u + 28u);
  for (const auto& entry : fs::directory_iterator(out)) {
    EXPECT_EQ(entry.path().string().find("partial"), std::string::npos) << entry.path();
  }
}

TEST(ProcessCliTest, SameInputSameOutputs) {
  const fs::path input =
      testing::RealData("davis240c_ecd_rotation_chunks/shapes_rotation/events.txt");
  const fs::path a = Out("process-same-a");
  const fs::path b = Out("process-same-b");
  ASSERT_EQ(Noctua("process " + input.string() + " --quiet --out " + a.string()).exit_code, 0);
  ASSERT_EQ(Noctua("process " + input.string() + " --quiet --out " + b.string()).exit_code, 0);
  EXPECT_EQ(Lines(a / "corners.txt"), Lines(b / "corners.txt"));
  // Detections carry wall-clock latencies; compare them without.
  const auto la = Lines(a / "detections.jsonl");
  const auto lb = Lines(b / "detections.jsonl");
  ASSERT_EQ(la.size(), lb.size());
  for (std::size_t i = 0; i < la.size(); ++i) {
    auto ja = nlohmann::json::parse(la[i]);
    auto jb = nlohmann::json::parse(lb[i]);
    ja.erase("latency_us");
    jb.erase("latency_us");
    EXPECT_EQ(ja, jb) << "slice " << i;
  }
}

TEST(ProcessCliTest, BadInputExitsWithTwoAndAClearMessage) {
  const testing::CliRun missing = Noctua("process /nonexistent/recording.aedat --quiet --out " +
                                         Out("process-missing").string());
  EXPECT_EQ(missing.exit_code, 2);
  EXPECT_NE(missing.output.find("/nonexistent/recording.aedat: no such file"), std::string::npos)
      << missing.output;

  // A file that fails part way leaves no trace: the folders the run created are gone again.
  const fs::path bad_line = fs::path(::testing::TempDir()) / "bad_line.txt";
  std::ofstream(bad_line) << "0.001 10 10 1\n0.002 x\n0.003 11 10 1\n";
  const fs::path top = Out("process-bad-line");
  const fs::path fresh = top / "new" / "folder";
  const testing::CliRun failed =
      Noctua("process " + bad_line.string() + " --quiet --out " + fresh.string());
  EXPECT_EQ(failed.exit_code, 2);
  EXPECT_NE(failed.output.find("bad_line.txt:2: bad x in '0.002 x'"), std::string::npos)
      << failed.output;
  EXPECT_FALSE(fs::exists(top));
  // In a folder that exists, the run's own folder goes and the rest stays.
  fs::create_directories(top / "kept");
  std::ofstream(top / "kept" / "note.txt") << "earlier work\n";
  EXPECT_EQ(
      Noctua("process " + bad_line.string() + " --quiet --out " + (top / "run").string()).exit_code,
      2);
  EXPECT_FALSE(fs::exists(top / "run"));
  EXPECT_TRUE(fs::exists(top / "kept" / "note.txt"));

  // Damaged timestamps are processed as they come, and said so on stderr.
  const fs::path backwards = fs::path(::testing::TempDir()) / "backwards.txt";
  std::ofstream(backwards) << "0.001 10 10 1\n0.003 11 10 1\n0.002 12 10 0\n";
  const testing::CliRun order = Noctua("process " + backwards.string() + " --quiet --out " +
                                       Out("process-backwards").string());
  EXPECT_EQ(order.exit_code, 0) << order.output;
  EXPECT_NE(order.output.find("noctua: note: " + backwards.string() +
                              ": 1 event(s) earlier than an event before them"),
            std::string::npos)
      << order.output;

  const fs::path junk = fs::path(::testing::TempDir()) / "junk.bin";
  std::ofstream(junk, std::ios::binary) << std::string("\x01\x02\x03\x04 not events", 16);
  const testing::CliRun unknown =
      Noctua("process " + junk.string() + " --quiet --out " + Out("process-junk").string());
  EXPECT_EQ(unknown.exit_code, 2);
  EXPECT_NE(unknown.output.find("unknown event-file format"), std::string::npos) << unknown.output;
}

TEST(ProcessCliTest, AMistypedFlagIsNamedEvenWhenTheFileIsMissing) {
  // With and without the required file, the message names the flag it did not expect.
  for (const std::string args : {"process --bogus", "process --quiet --bogus 3", "--bogus"}) {
    const testing::CliRun run = Noctua(args);
    EXPECT_EQ(run.exit_code, 2) << args;
    EXPECT_NE(run.output.find("noctua: error: The following argument was not expected: --bogus"),
              std::string::npos)
        << args << ": " << run.output;
  }
  const testing::CliRun plain = Noctua("process --quiet");
  EXPECT_EQ(plain.exit_code, 2);
  EXPECT_NE(plain.output.find("noctua: error: file is required"), std::string::npos)
      << plain.output;
}

TEST(ProcessCliTest, ParamsFileErrorsNameFileLineAndField) {
  const fs::path input =
      testing::RealData("davis240c_ecd_rotation_chunks/shapes_rotation/events.txt");
  const fs::path yaml = fs::path(::testing::TempDir()) / "params.yaml";
  struct Case {
    const char* yaml;
    const char* message;
  };
  const Case cases[] = {
      {"filter:\n  window: 9\n  dt_usec: 5000\n", "params.yaml:3:3: filter.dt_usec: unknown field"},
      {"filter:\n  k: many\n", "params.yaml:2:6: filter.k: expected an integer"},
      {"filter:\n  window: 8\n", "filter.window"},
      {"slicer:\n  events_per_slice: 4294968296\n",
       "params.yaml:2:21: slicer.events_per_slice: expected an integer in 0..4294967295"},
      // A stage's own check, in the file's terms: the field's YAML path, line and column.
      {"slicer:\n  max_duration_us: 500\n  min_duration_us: 600\n",
       "params.yaml:2:20: slicer.max_duration_us = 500: expected > 0 and >= min_duration_us (600)"},
      // A key given twice is an error, not a silent choice of one.
      {"filter: {k: 4}\nfilter: {k: 2}\n",
       "params.yaml:2:1: filter: duplicate key (first given on line 1)"},
      {"42\n", "params.yaml:1:1: expected a mapping of field names to values"},
      {"detector: {velocity: fast}\n", "detector.velocity: expected one of"},
  };
  testing::CliRun run;
  for (const Case& c : cases) {
    std::ofstream(yaml, std::ios::trunc) << c.yaml;
    run = Noctua("process " + input.string() + " --quiet --params " + yaml.string() + " --out " +
                 Out("process-params").string());
    EXPECT_EQ(run.exit_code, 2) << c.yaml;
    EXPECT_NE(run.output.find(c.message), std::string::npos) << c.yaml << run.output;
  }

  // Without corners the panels still come out (the corner panel is empty).
  std::ofstream(yaml, std::ios::trunc) << "detect_corners: false\n";
  const fs::path no_corners = Out("process-no-corners");
  run = Noctua("process " + input.string() + " --quiet --params " + yaml.string() + " --out " +
               no_corners.string());
  ASSERT_EQ(run.exit_code, 0) << run.output;
  EXPECT_TRUE(fs::exists(no_corners / "panels.png"));
  EXPECT_TRUE(io::ReadAllEvents(no_corners / "corners.txt").empty());

  // A valid file changes the effective parameters written to summary.json.
  std::ofstream(yaml, std::ios::trunc)
      << "filter: {k: 3, dt_us: 4000}\ncorners: {score: corrected}\n"
         "detector: {max_dropped_in_a_row: 7, polarity_planes: false}\n";
  const fs::path out = Out("process-params-ok");
  run = Noctua("process " + input.string() + " --quiet --params " + yaml.string() + " --out " +
               out.string());
  ASSERT_EQ(run.exit_code, 0) << run.output;
  std::ifstream summary_file(out / "summary.json");
  const auto summary = nlohmann::json::parse(summary_file);
  EXPECT_EQ(summary["params"]["filter"]["k"], 3);
  EXPECT_EQ(summary["params"]["filter"]["dt_us"], 4000);
  EXPECT_EQ(summary["params"]["corners"]["score"], "corrected");
  EXPECT_EQ(summary["params"]["detector"]["max_dropped_in_a_row"], 7);
  EXPECT_EQ(summary["params"]["detector"]["polarity_planes"], false);
}

TEST(ProcessCliTest, VideoIsWritten) {
  const fs::path input =
      testing::RealData("davis240c_ecd_rotation_chunks/shapes_rotation/events.txt");
  const fs::path out = Out("process-video");
  const testing::CliRun run =
      Noctua("process " + input.string() + " --quiet --video --frame-ms 10 --out " + out.string());
  ASSERT_EQ(run.exit_code, 0) << run.output;
  ASSERT_TRUE(fs::exists(out / "panels.mp4"));
  // An MP4 starts with an 'ftyp' box.
  std::ifstream mp4(out / "panels.mp4", std::ios::binary);
  char head[8] = {};
  mp4.read(head, 8);
  EXPECT_EQ(std::string(head + 4, 4), "ftyp");
  EXPECT_GT(fs::file_size(out / "panels.mp4"), 10000u);
  // One frame per 10 ms of the recording's span, from its first event on.
  const auto events = io::ReadAllEvents(input);
  std::ifstream summary_file(out / "summary.json");
  const auto summary = nlohmann::json::parse(summary_file);
  EXPECT_EQ(summary["video_frames"], (events.back().t - events.front().t) / 10000 + 1);
}

TEST(ProcessCliTest, VideoCutsLongStretchesWithoutEvents) {
  // Two events, a two-minute pause, two events: at 1 s per frame the pause would be 119 empty
  // frames; it is cut to 30. Frames: [0, 1 s), then 30 empty ones before [120 s, 121 s).
  const fs::path input = fs::path(::testing::TempDir()) / "pause.txt";
  std::ofstream(input) << "0.0 10 10 1\n0.5 11 10 1\n120.0 12 10 0\n120.5 13 10 0\n";
  const fs::path out = Out("process-video-pause");
  const testing::CliRun run = Noctua("process " + input.string() +
                                     " --quiet --video --frame-ms 1000 --out " + out.string());
  ASSERT_EQ(run.exit_code, 0) << run.output;
  std::ifstream summary_file(out / "summary.json");
  const auto summary = nlohmann::json::parse(summary_file);
  EXPECT_EQ(summary["video_frames"], 32);
}

}  // namespace
}  // namespace noctua
