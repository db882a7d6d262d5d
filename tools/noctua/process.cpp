// `noctua process FILE`: the paper's perception pipeline on a recording. Writes summary.json,
// detections.jsonl, the corner events, panels.png and, with --video, an MP4 of the panels.

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>
#include <optional>

#include "core/check.hpp"
#include "core/io/event_reader.hpp"
#include "core/pipeline.hpp"
#include "core/timing.hpp"
#include "tools/noctua/commands.hpp"
#include "tools/noctua/panels.hpp"
#include "tools/noctua/params.hpp"

namespace noctua::cli {
namespace {

constexpr std::size_t kChunk = 1 << 16;

struct ProcessOptions {
  std::filesystem::path input;
  std::filesystem::path out;
  std::filesystem::path params_yaml;
  std::string sensor;
  std::string format;
  bool video = false;
  double frame_ms = 33.333;
  bool quiet = false;
};

Resolution ParseSensor(const std::string& s) {
  Resolution r;
  char x = 0;
  char extra = 0;
  if (std::sscanf(s.c_str(), "%d%c%d%c", &r.width, &x, &r.height, &extra) != 3 || x != 'x' ||
      !r.valid() || r.width > kMaxSensorSide || r.height > kMaxSensorSide) {
    throw Error("--sensor: expected WIDTHxHEIGHT such as 240x180, each side 1.." +
                std::to_string(kMaxSensorSide) + ", got '" + s + "'");
  }
  return r;
}

nlohmann::json ObjectJson(const Object& o) {
  return {{"bbox", {o.x_min, o.y_min, o.x_max, o.y_max}},
          {"centroid", {o.cx, o.cy}},
          {"event_count", o.event_count},
          {"velocity_px_s", {o.vx_px_s, o.vy_px_s}},
          {"plane_normal", {o.normal.x(), o.normal.y(), o.normal.z()}}};
}

nlohmann::json StageJson(const StageCounters& c) {
  return {
      {"events_in", c.events_in},
      {"events_out", c.events_out},
      {"seconds", c.seconds},
      {"events_per_second", c.seconds > 0 ? static_cast<double>(c.events_in) / c.seconds : 0.0}};
}

void RunProcess(const ProcessOptions& opts) {
  io::ReaderOptions reader_options;
  if (!opts.sensor.empty()) reader_options.resolution = ParseSensor(opts.sensor);
  if (!opts.format.empty()) reader_options.format = io::ParseFormat(opts.format);
  PipelineParams params;
  if (!opts.params_yaml.empty()) LoadPipelineParams(opts.params_yaml, params);
  auto reader = io::OpenEvents(opts.input, reader_options);
  const Resolution res = reader->resolution();
  const std::filesystem::path out =
      opts.out.empty() ? std::filesystem::path("out") / opts.input.stem() : opts.out;
  // Every output is written into a staging folder and moved into place once all are complete;
  // an interruption unwinds through it (the scope outlives the staging folder).
  const InterruptScope interrupts;
  StagedOutputs staged(out);

  // Pass 1: the whole stream through the pipeline, streaming every output.
  Pipeline pipeline(res, params);
  std::ofstream detections(staged.Path("detections.jsonl"), std::ios::binary | std::ios::trunc);
  NOCTUA_THROW_UNLESS(detections.good(), staged.Path("detections.jsonl").string()
                                             << ": cannot create");
  auto corner_writer = io::CreateEventWriter(staged.Path("corners.txt"), io::Format::kText, res);
  const int scale = res.width <= 400 ? 2 : 1;
  std::unique_ptr<cv::VideoWriter> video;
  PanelRenderer frame(res, scale);
  const auto frame_us = static_cast<int64_t>(opts.frame_ms * 1000.0);
  constexpr int64_t kMaxQuietFrames = 30;
  int64_t frame_begin = INT64_MIN;
  uint64_t video_frames = 0;
  std::vector<Object> last_objects;
  std::vector<std::pair<int64_t, std::vector<Object>>> slice_objects;  // (t_end, objects)
  std::size_t next_slice_objects = 0;
  auto emit_frame = [&](int64_t t_begin) {
    frame.SetObjects(last_objects);
    const cv::Mat img = frame.Render(opts.input.filename().string() +
                                     "  t = " + std::to_string(t_begin / 1000) + " ms");
    if (!video) {
      video = std::make_unique<cv::VideoWriter>(staged.Path("panels.mp4").string(),
                                                cv::VideoWriter::fourcc('m', 'p', '4', 'v'), 30.0,
                                                img.size());
      NOCTUA_THROW_UNLESS(video->isOpened(), out.string()
                                                 << ": cannot open an MP4 writer (OpenCV videoio "
                                                    "without an FFmpeg backend?)");
    }
    video->write(img);
    ++video_frames;
    frame.Clear();
  };

  // The panel window: one slice, found again by its index in the second pass.
  struct Best {
    uint64_t object_events = 0;
    std::size_t events = 0;
    std::optional<uint64_t> slice;
    int64_t t_begin = 0;
    int64_t t_end = -1;
    int64_t t_first = 0;  ///< Times of the slice's earliest and latest events.
    int64_t t_last = -1;
    std::vector<Object> objects;
  } best;
  uint64_t events_in = 0;
  uint64_t corners_total = 0;
  uint64_t largest_slice = 0;
  std::vector<Event> chunk;
  std::vector<Event> filtered;
  std::vector<Event> corners;
  chunk.reserve(kChunk);
  const auto start = SteadyClock::now();
  auto last_progress = start;
  const auto on_slice = [&](const SliceReport& r, EventSpan events) {
    nlohmann::json objects = nlohmann::json::array();
    uint64_t object_events = 0;
    for (const Object& o : r.objects) {
      objects.push_back(ObjectJson(o));
      object_events += o.event_count;
    }
    largest_slice = std::max<uint64_t>(largest_slice, events.size());
    detections << nlohmann::json{{"slice", r.slice.index},
                                 {"t_begin_us", r.slice.t_begin_us},
                                 {"t_end_us", r.slice.t_end_us},
                                 {"events", events.size()},
                                 {"corners", r.corners},
                                 {"latency_us", r.latency_seconds * 1e6},
                                 {"objects", objects}}
                      .dump()
               << "\n";
    // The panel window: the slice with the most object events, else the largest slice.
    if (object_events > best.object_events ||
        (best.object_events == 0 && events.size() > best.events)) {
      // The raw panel spans the slice's earliest to latest event (its first and last, for a
      // stream in time order).
      const auto [earliest, latest] = std::minmax_element(
          events.begin(), events.end(), [](const Event& a, const Event& b) { return a.t < b.t; });
      best = {object_events,    events.size(), r.slice.index, r.slice.t_begin_us,
              r.slice.t_end_us, earliest->t,   latest->t,     r.objects};
    }
    if (opts.video) slice_objects.emplace_back(r.slice.t_end_us, r.objects);
  };
  while (true) {
    ThrowIfInterrupted();
    chunk.clear();
    if (reader->Read(chunk, kChunk) == 0) break;
    events_in += chunk.size();
    filtered.clear();
    corners.clear();
    pipeline.Process(chunk, on_slice, &filtered, &corners);
    corner_writer->Write(corners);
    corners_total += corners.size();
    if (opts.video) {
      // Split this chunk's events into frames of frame_ms of sensor time.
      std::size_t ri = 0, fi = 0, ci = 0;
      if (frame_begin == INT64_MIN) frame_begin = chunk.front().t;
      while (true) {
        int64_t frame_end = 0;
        if (__builtin_add_overflow(frame_begin, frame_us, &frame_end)) break;  // t near INT64_MAX
        auto take = [frame_end](const std::vector<Event>& v, std::size_t& i) {
          const std::size_t b = i;
          while (i < v.size() && v[i].t < frame_end) ++i;
          return EventSpan(v).subspan(b, i - b);
        };
        frame.AddRaw(take(chunk, ri));
        frame.AddFiltered(take(filtered, fi));
        frame.AddCorners(take(corners, ci));
        if (ri == chunk.size()) break;
        // The objects shown are those of the latest slice closed by the frame's end.
        while (next_slice_objects < slice_objects.size() &&
               slice_objects[next_slice_objects].first <= frame_end) {
          last_objects = slice_objects[next_slice_objects++].second;
        }
        emit_frame(frame_begin);
        frame_begin = frame_end;
        // A stretch without events longer than kMaxQuietFrames frames is cut to that many, so
        // that a pause (or a damaged timestamp far ahead) does not become hours of empty video.
        int64_t ahead = 0;
        if (__builtin_sub_overflow(chunk[ri].t, frame_begin, &ahead)) ahead = 0;
        const int64_t quiet = ahead / frame_us;
        if (quiet > kMaxQuietFrames) frame_begin += (quiet - kMaxQuietFrames) * frame_us;
      }
    }
    slice_objects.erase(slice_objects.begin(),
                        slice_objects.begin() + static_cast<long>(next_slice_objects));
    next_slice_objects = 0;
    const auto now = SteadyClock::now();
    if (!opts.quiet && now - last_progress > std::chrono::seconds(1)) {
      std::cerr << "process: " << events_in << " events, t = " << chunk.back().t / 1000 << " ms\r"
                << std::flush;
      last_progress = now;
    }
  }
  pipeline.Finish(on_slice);
  if (opts.video && frame_begin != INT64_MIN) {
    if (!slice_objects.empty()) last_objects = slice_objects.back().second;
    emit_frame(frame_begin);
  }
  const double wall = SecondsSince(start);
  if (video) video->release();

  // Pass 2: the same deterministic run again, keeping the panel window's slice: its filtered
  // events and its corners exactly as detections.jsonl counts them, and the raw events over the
  // time from its earliest event to its latest.
  PanelRenderer panels(res, scale);
  nlohmann::json panel_counts = {{"slice", nullptr},
                                 {"raw_events", 0},
                                 {"filtered_events", 0},
                                 {"corner_events", 0},
                                 {"objects", best.objects.size()}};
  uint64_t raw_events = 0;  // raw events shown, counted over the chunks of pass 2
  if (best.slice) {
    auto again = io::OpenEvents(opts.input, reader_options);
    Pipeline replay(res, params);
    std::vector<Event> pending_corners;  // corners of the replay not yet matched to a slice
    std::size_t matched = 0;
    std::vector<Event> slice_corners;
    std::vector<Event> raw_window;
    bool shown = false;
    const auto on_replay_slice = [&](const SliceReport& r, EventSpan events) {
      // The corners are a subsequence of the filtered stream, which the slices partition in
      // order (the pipeline counts each slice's corners the same way).
      const bool wanted = r.slice.index == *best.slice;
      for (const Event& e : events) {
        if (matched < pending_corners.size() && pending_corners[matched] == e) {
          if (wanted) slice_corners.push_back(pending_corners[matched]);
          ++matched;
        }
      }
      if (wanted) {
        panels.AddFiltered(events);
        panels.AddCorners(slice_corners);
        panel_counts["slice"] = r.slice.index;
        panel_counts["filtered_events"] = events.size();
        panel_counts["corner_events"] = slice_corners.size();
        shown = true;
      }
    };
    while (!shown || (!chunk.empty() && chunk.back().t <= best.t_last)) {
      ThrowIfInterrupted();
      chunk.clear();
      if (again->Read(chunk, kChunk) == 0) break;
      if (!shown) {
        replay.Process(chunk, on_replay_slice, nullptr, &pending_corners);
        pending_corners.erase(pending_corners.begin(),
                              pending_corners.begin() + static_cast<long>(matched));
        matched = 0;
      }
      // The raw events over the panel slice's time, kept one by one: a damaged stream's chunk
      // need not be in time order.
      raw_window.clear();
      for (const Event& ev : chunk) {
        if (ev.t >= best.t_first && ev.t <= best.t_last) raw_window.push_back(ev);
      }
      panels.AddRaw(raw_window);
      raw_events += raw_window.size();
    }
    if (!shown) replay.Finish(on_replay_slice);  // the window is the last, flushed slice
  }
  panel_counts["raw_events"] = raw_events;
  panels.SetObjects(best.objects);
  char caption[160];
  std::snprintf(caption, sizeof caption, "%s  window %.3f .. %.3f ms",
                opts.input.filename().c_str(), static_cast<double>(best.t_begin) / 1000.0,
                static_cast<double>(best.t_end) / 1000.0);
  NOCTUA_THROW_UNLESS(cv::imwrite(staged.Path("panels.png").string(), panels.Render(caption)),
                      out.string() << ": cannot write panels.png");

  const PipelineCounters c = pipeline.counters();
  nlohmann::json warnings = reader->warnings();
  nlohmann::json summary = {
      {"input", opts.input.string()},
      {"format", io::FormatName(reader->format())},
      {"sensor", {{"width", res.width}, {"height", res.height}}},
      {"events_in", events_in},
      {"events_kept_by_filter", c.filter.events_out},
      {"slices", c.slices},
      {"largest_slice_events", largest_slice},
      {"objects", c.objects},
      {"corners", corners_total},
      {"time_span_us", nullptr},
      {"wall_seconds", wall},
      {"events_per_second", wall > 0 ? static_cast<double>(events_in) / wall : 0.0},
      {"stages",
       {{"filter", StageJson(c.filter)},
        {"slicer", StageJson(c.slicer)},
        {"detector", StageJson(c.detector)},
        {"corners", StageJson(c.corners)}}},
      {"slice_latency_us",
       {{"max", c.max_latency_seconds * 1e6},
        {"mean",
         c.slices > 0 ? c.sum_latency_seconds / static_cast<double>(c.slices) * 1e6 : 0.0}}},
      {"panel_window_us", {best.t_begin, best.t_end}},
      {"panel", panel_counts},
      {"params", PipelineParamsJson(params)},
      {"reader_warnings", warnings},
      {"outputs", {"summary.json", "detections.jsonl", "corners.txt", "panels.png"}},
  };
  if (video) {
    summary["outputs"].push_back("panels.mp4");
    summary["video_frames"] = video_frames;
  }
  summary.erase("time_span_us");
  // Every output is put in place only once all of them are complete.
  corner_writer->Close();
  detections.close();
  NOCTUA_THROW_UNLESS(!detections.fail(), staged.Path("detections.jsonl").string()
                                              << ": write failed");
  if (video) video->release();
  WriteFileAtomic(staged.Path("summary.json"), summary.dump(2) + "\n");
  ThrowIfInterrupted();
  staged.Commit({"panels.mp4"}, "summary.json");
  if (!opts.quiet) std::cerr << std::string(60, ' ') << "\r";
  for (const std::string& w : reader->warnings()) {
    std::cerr << "noctua: note: " << w << "\n";
  }
  std::printf(
      "%s: %llu events, %llu kept, %llu slices, %llu objects, %llu corners, %.2f M events/s -> "
      "%s\n",
      opts.input.filename().c_str(), static_cast<unsigned long long>(events_in),
      static_cast<unsigned long long>(c.filter.events_out),
      static_cast<unsigned long long>(c.slices), static_cast<unsigned long long>(c.objects),
      static_cast<unsigned long long>(corners_total),
      wall > 0 ? static_cast<double>(events_in) / wall / 1e6 : 0.0, out.c_str());
}

}  // namespace

void AddProcessCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand("process", "Run the perception pipeline on an event recording");
  auto opts = std::make_shared<ProcessOptions>();
  cmd->add_option("file", opts->input,
                  "Event file (text, AEDAT 2.0/4.0, HDF5, EVT 2.0/3.0, DAT, npy)")
      ->required();
  cmd->add_option("--out", opts->out, "Output folder (default out/<file stem>)");
  cmd->add_option("--params", opts->params_yaml, "YAML file of stage parameters");
  cmd->add_option("--sensor", opts->sensor, "Sensor size WxH for formats that do not carry it");
  cmd->add_option("--format", opts->format, "Force the input format instead of detecting it");
  cmd->add_flag("--video", opts->video, "Also write panels.mp4 over the whole recording");
  cmd->add_option("--frame-ms", opts->frame_ms, "Sensor time per video frame")
      ->check(CLI::Range(1.0, 3600e3))
      ->capture_default_str();
  cmd->add_flag("--quiet", opts->quiet, "No progress on stderr");
  cmd->callback([opts] { RunProcess(*opts); });
}

}  // namespace noctua::cli
