// `noctua render FILE` runs one scenario case with the ego's night camera: the world as in
// `noctua run`, rendered at adaptive times, turned into DAVIS-240 events with a label per event,
// conventional frames and ground truth. See scenarios/README.md for the outputs' layout.

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>
#include <sstream>

#include "core/check.hpp"
#include "core/io/event_reader.hpp"
#include "core/io/frames.hpp"
#include "core/timing.hpp"
#include "sim/closed_loop.hpp"
#include "sim/gl_context.hpp"
#include "sim/night_camera.hpp"
#include "sim/scenario.hpp"
#include "tools/noctua/commands.hpp"

namespace noctua::cli {
namespace {

struct RenderOptions {
  std::filesystem::path input;
  std::vector<std::string> sets;
  std::optional<uint64_t> seed;
  std::string controller;
  std::filesystem::path out;
  std::string format = "h5";
  bool video = false;
  std::string backend = "auto";
  int threads = 0;
  bool quiet = false;
};

/// The event formats `render` writes, by their --format names, with the file name used.
struct OutputFormat {
  io::Format format;
  const char* file;
};

OutputFormat ParseOutputFormat(const std::string& name) {
  if (name == "h5" || name == "hdf5") return {io::Format::kHdf5Dsec, "events.h5"};
  if (name == "txt" || name == "text") return {io::Format::kText, "events.txt"};
  if (name == "aedat4") return {io::Format::kAedat4, "events.aedat4"};
  throw Error("--format: expected h5, txt or aedat4, got '" + name + "'");
}

nlohmann::json Box(const std::optional<std::array<double, 4>>& b) {
  if (!b) return nullptr;
  return {(*b)[0], (*b)[1], (*b)[2], (*b)[3]};
}

nlohmann::json Box(const std::optional<std::array<int, 4>>& b) {
  if (!b) return nullptr;
  return {(*b)[0], (*b)[1], (*b)[2], (*b)[3]};
}

/// One line of ground_truth.jsonl.
std::string TruthLine(const sim::Scenario& scenario, const sim::GroundTruthRow& row) {
  const Eigen::Quaterniond q(row.camera_pose.linear());
  const Eigen::Vector3d c = row.camera_pose.translation();
  nlohmann::json actors = nlohmann::json::array();
  for (const sim::ActorTruth& a : row.actors) {
    actors.push_back({{"id", scenario.actors[a.index].id},
                      {"object", a.object_id},
                      {"x_m", a.state.x_m},
                      {"y_m", a.state.y_m},
                      {"yaw_rad", a.state.yaw_rad},
                      {"vx_mps", a.state.vx_mps},
                      {"vy_mps", a.state.vy_mps},
                      {"projected_box", Box(a.projected_box)},
                      {"visible_box", Box(a.visible_box)},
                      {"visible_pixels", a.visible_pixels},
                      {"min_depth_m", a.visible_pixels > 0 ? nlohmann::json(a.min_depth_m)
                                                           : nlohmann::json(nullptr)}});
  }
  const nlohmann::json line = {
      {"t_us", row.t_us},
      {"ego",
       {{"x_m", row.ego.x_m},
        {"y_m", row.ego.y_m},
        {"yaw_rad", row.ego.yaw_rad},
        {"speed_mps", row.ego.speed_mps},
        {"yaw_rate_rps", row.ego.yaw_rate_rps()}}},
      {"camera",
       {{"position_m", {c.x(), c.y(), c.z()}}, {"quaternion_wxyz", {q.w(), q.x(), q.y(), q.z()}}}},
      {"actors", actors}};
  return line.dump() + "\n";
}

/// The --video picture: the events of one frame period coloured by label beside the
/// conventional frame, both scaled up.
class VideoPanel {
 public:
  VideoPanel(Resolution res, int scale)
      : res_(res), scale_(scale), events_(res.height, res.width, CV_8UC3) {
    Clear();
  }
  void Clear() { events_.setTo(cv::Scalar(0, 0, 0)); }
  void Add(const Event& e, const sim::EventLabel& label) {
    cv::Vec3b colour;  // BGR
    switch (label.source) {
      case sim::EventSource::kSignal:
        colour = e.on ? cv::Vec3b(255, 255, 255) : cv::Vec3b(255, 160, 60);
        break;
      case sim::EventSource::kShot:
        colour = cv::Vec3b(40, 40, 230);
        break;
      case sim::EventSource::kLeak:
        colour = cv::Vec3b(0, 220, 255);
        break;
      case sim::EventSource::kHot:
        colour = cv::Vec3b(230, 0, 230);
        break;
    }
    events_.at<cv::Vec3b>(e.y, e.x) = colour;
  }
  cv::Mat Compose(const std::vector<uint8_t>* frame, const std::string& caption) const {
    cv::Mat right(res_.height, res_.width, CV_8UC3, cv::Scalar(0, 0, 0));
    if (frame != nullptr) {
      const cv::Mat grey(res_.height, res_.width, CV_8UC1, const_cast<uint8_t*>(frame->data()));
      cv::cvtColor(grey, right, cv::COLOR_GRAY2BGR);
    }
    cv::Mat both;
    cv::hconcat(events_, right, both);
    cv::Mat big;
    cv::resize(both, big, cv::Size(), scale_, scale_, cv::INTER_NEAREST);
    cv::Mat out(big.rows + 24, big.cols, CV_8UC3, cv::Scalar(0, 0, 0));
    big.copyTo(out(cv::Rect(0, 24, big.cols, big.rows)));
    cv::putText(out, caption, cv::Point(6, 17), cv::FONT_HERSHEY_SIMPLEX, 0.5,
                cv::Scalar(220, 220, 220), 1, cv::LINE_AA);
    return out;
  }

 private:
  Resolution res_;
  int scale_;
  cv::Mat events_;
};

nlohmann::json SensorJson(const sim::SensorConfig& c) {
  const sim::EventEmulator::Params& e = c.events;
  const sim::DavisNoise::Params& n = e.noise;
  return {{"preset", c.preset},
          {"emulator",
           {{"dark_lux", e.dark_lux},
            {"threshold_on", e.threshold_on},
            {"threshold_off", e.threshold_off},
            {"threshold_mismatch", e.threshold_mismatch},
            {"threshold_jitter", e.threshold_jitter},
            {"low_pass", e.low_pass},
            {"cutoff_max_hz", e.cutoff_max_hz},
            {"refractory_s", e.refractory_s},
            {"latency_s", e.latency_s},
            {"readout_max_eps", e.readout_max_eps},
            {"noise",
             {{"shot_rate_hz", n.shot_rate_hz},
              {"shot_on_off_ratio", n.shot_on_off_ratio},
              {"leak_rate_hz", n.leak_rate_hz},
              {"hot_pixels", n.hot_pixels}}}}},
          {"sampling",
           {{"threshold_fraction", c.sampling.threshold_fraction},
            {"min_rate_hz", c.sampling.min_rate_hz},
            {"max_rate_hz", c.sampling.max_rate_hz},
            {"max_flow_px", c.sampling.max_flow_px},
            {"ground_truth_hz", c.ground_truth_hz},
            {"supersample", c.supersample}}},
          {"aps",
           {{"enabled", c.aps_enabled},
            {"frame_rate_hz", c.aps.frame_rate_hz},
            {"exposure_s", c.aps.exposure_s},
            {"gain_dn_per_electron", c.aps.gain_dn_per_electron},
            {"read_noise_electrons", c.aps.read_noise_electrons},
            {"bits", c.aps.bits}}}};
}

void RunRender(const RenderOptions& o) {
  const auto wall_start = SteadyClock::now();
  const OutputFormat format = ParseOutputFormat(o.format);
  const sim::GlBackend backend = sim::ParseGlBackend(o.backend);
  NOCTUA_THROW_UNLESS(o.threads >= 0 && o.threads <= 64,
                      "--threads: expected 0 .. 64 llvmpipe threads, got " << o.threads);
  std::vector<sim::Override> overrides;
  for (const auto& s : o.sets) overrides.push_back(sim::ParseOverride(s));
  const sim::ScenarioFile file = sim::LoadScenarioFile(o.input, overrides);
  const sim::Scenario scenario = sim::ResolveSingle(file, o.seed.value_or(file.default_seed));
  const sim::SensorConfig sensor = sim::ResolveSensor(scenario);
  sim::RunOptions run_options;
  run_options.controller = o.controller;
  sim::CheckRunnable(scenario, run_options);

  const std::filesystem::path out =
      o.out.empty() ? std::filesystem::path("out/render") / scenario.id : o.out;
  const InterruptScope interrupts;  // outlives the staging folder: an interruption removes it
  StagedOutputs staged(out);
  const sim::CameraMount& mount = scenario.ego.camera;
  const Resolution res{mount.width_px, mount.height_px};
  std::unique_ptr<sim::GlContext> context =
      sim::GlContext::Create(backend, res.width, res.height, o.threads);
  sim::NightCamera camera(scenario, *context, sensor, scenario.seed);

  std::unique_ptr<io::EventWriter> events_out =
      io::CreateEventWriter(staged.Path(format.file), format.format, res);
  const bool labels_inline = events_out->SupportsLabels();
  const std::filesystem::path labels_path = staged.Path("labels.csv");
  std::ofstream labels_csv;
  if (!labels_inline) {
    labels_csv.open(labels_path, std::ios::binary | std::ios::trunc);
    NOCTUA_THROW_UNLESS(labels_csv.good(), labels_path.string() << ": cannot create");
    labels_csv << "source,object\n";
  }
  std::unique_ptr<io::FrameWriter> frames_out;
  if (sensor.aps_enabled) {
    frames_out = std::make_unique<io::FrameWriter>(staged.Path("frames.h5"), res);
  }

  std::unique_ptr<cv::VideoWriter> video;
  VideoPanel panel(res, 2);
  // Video frame k shows the events of [k, k + 1) frame periods, beside the last conventional
  // frame whose exposure ended by the end of that period.
  const double video_rate_hz = sensor.aps_enabled ? sensor.aps.frame_rate_hz : 30.0;
  auto video_boundary_us = [&](int64_t k) {
    return static_cast<int64_t>(std::llround(static_cast<double>(k) * 1e6 / video_rate_hz));
  };
  int64_t video_index = 0;
  std::vector<uint8_t> last_frame;
  std::vector<sim::ApsFrame> pending_frames;  // Completed, not yet shown.
  auto write_video_frame = [&](int64_t t_us) {
    const cv::Mat img = panel.Compose(last_frame.empty() ? nullptr : &last_frame,
                                      scenario.id + "  t = " + std::to_string(t_us / 1000) + " ms");
    if (!video) {
      video = std::make_unique<cv::VideoWriter>(staged.Path("video.mp4").string(),
                                                cv::VideoWriter::fourcc('m', 'p', '4', 'v'),
                                                video_rate_hz, img.size());
      NOCTUA_THROW_UNLESS(video->isOpened(), out.string()
                                                 << ": cannot open an MP4 writer (OpenCV videoio "
                                                    "without an FFmpeg backend?)");
    }
    video->write(img);
    panel.Clear();
  };

  std::string truth_text;
  std::vector<Event> events;
  std::vector<sim::EventLabel> labels;
  std::vector<uint8_t> source;
  std::vector<int32_t> object;
  std::vector<sim::GroundTruthRow> truth;
  sim::ApsFrame frame;
  uint64_t events_total = 0;
  uint64_t frames_total = 0;
  double write_s = 0.0;
  std::array<uint64_t, 4> by_source{};
  std::array<uint64_t, 2> on_off{};  // OFF, ON

  auto drain = [&](bool final) {
    ThrowIfInterrupted();
    const auto start = SteadyClock::now();
    camera.TakeEvents(events, labels);
    if (!events.empty()) {
      events_out->Write(events);
      source.resize(labels.size());
      object.resize(labels.size());
      for (std::size_t i = 0; i < labels.size(); ++i) {
        source[i] = static_cast<uint8_t>(labels[i].source);
        object[i] = labels[i].object_id;
        ++by_source[source[i]];
        ++on_off[events[i].on ? 1 : 0];
      }
      if (labels_inline) {
        events_out->WriteLabels(source, object);
      } else {
        for (std::size_t i = 0; i < labels.size(); ++i) {
          labels_csv << static_cast<int>(source[i]) << ',' << object[i] << '\n';
        }
      }
      events_total += events.size();
    }
    camera.TakeGroundTruth(truth);
    for (const sim::GroundTruthRow& row : truth) truth_text += TruthLine(scenario, row);
    while (camera.PopFrame(frame)) {
      frames_out->Write(frame.t_start_ns / 1000, frame.t_end_ns / 1000, frame.pixels);
      if (o.video) pending_frames.push_back(frame);
      ++frames_total;
    }
    if (o.video) {
      auto close_video_frame = [&] {
        const int64_t end_us = video_boundary_us(video_index + 1);
        std::size_t shown = 0;
        while (shown < pending_frames.size() && pending_frames[shown].t_end_ns / 1000 <= end_us) {
          last_frame = pending_frames[shown++].pixels;
        }
        pending_frames.erase(pending_frames.begin(),
                             pending_frames.begin() + static_cast<std::ptrdiff_t>(shown));
        write_video_frame(video_boundary_us(video_index));
        ++video_index;
      };
      for (std::size_t i = 0; i < events.size(); ++i) {
        while (events[i].t >= video_boundary_us(video_index + 1)) close_video_frame();
        panel.Add(events[i], labels[i]);
      }
      if (final) close_video_frame();
    }
    write_s += SecondsSince(start);
  };

  double last_progress = -1.0;
  run_options.observer = [&](const sim::World& world, bool last) {
    if (!camera.Observe(world, last)) return;
    drain(false);
    if (!o.quiet && world.time_s() - last_progress >= 0.25) {
      last_progress = world.time_s();
      std::cerr << "render: t = " << std::fixed << std::setprecision(2) << world.time_s() << " s, "
                << events_total << " events\r" << std::flush;
    }
  };
  const sim::RunResult result = sim::Run(scenario, run_options);
  camera.Finish();
  drain(true);
  if (!o.quiet) std::cerr << std::string(60, ' ') << "\r";

  const double wall = SecondsSince(wall_start);
  const sim::NightCameraCounters& c = camera.counters();
  const sim::EmulatorCounters& ec = camera.emulator().counters();
  const double sim_s = result.sim_time_s;
  const double pixels = static_cast<double>(res.pixels());
  nlohmann::json by_label = nlohmann::json::object();
  for (int s = 0; s < 4; ++s) {
    const auto n = static_cast<double>(by_source[static_cast<std::size_t>(s)]);
    by_label[sim::EventSourceName(static_cast<sim::EventSource>(s))] = {
        {"events", by_source[static_cast<std::size_t>(s)]},
        {"events_per_s", sim_s > 0 ? n / sim_s : 0.0},
        {"per_pixel_hz", sim_s > 0 ? n / sim_s / pixels : 0.0}};
  }
  const double camera_work = c.render_s + c.emulate_s + c.aps_s + c.other_s;
  nlohmann::json outputs = {format.file, "ground_truth.jsonl", "run.json", "trajectory.csv",
                            "summary.json"};
  if (!labels_inline) outputs.push_back("labels.csv");
  if (frames_out) outputs.push_back("frames.h5");
  if (video) outputs.push_back("video.mp4");
  const nlohmann::json summary = {
      {"schema", "noctua/render/1"},
      {"scenario", scenario.id},
      {"file", scenario.file.string()},
      {"seed", scenario.seed},
      {"controller", result.controller},
      {"end_reason", result.end_reason},
      {"collision", result.metrics.collision},
      {"sensor", SensorJson(sensor)},
      {"resolution", {{"width", res.width}, {"height", res.height}}},
      {"gl", {{"backend", sim::ToString(context->backend())}, {"renderer", context->renderer()}}},
      {"sim_time_s", sim_s},
      {"events", events_total},
      {"events_per_s", sim_s > 0 ? static_cast<double>(events_total) / sim_s : 0.0},
      {"on_off_ratio",
       on_off[0] > 0 ? static_cast<double>(on_off[1]) / static_cast<double>(on_off[0]) : 0.0},
      {"by_label", by_label},
      {"frames", frames_total},
      {"ground_truth_rows", std::count(truth_text.begin(), truth_text.end(), '\n')},
      {"samples",
       {{"count", c.samples},
        {"rate_hz", sim_s > 0 ? static_cast<double>(c.samples) / sim_s : 0.0},
        {"min_interval_s", c.min_interval_s},
        {"max_interval_s", c.max_interval_s},
        {"at_max_rate", c.samples_at_max_rate},
        {"by_flow", c.samples_by_flow},
        {"by_log_change", c.samples_by_log},
        {"over_fraction", c.samples_over_fraction}}},
      {"emulator",
       {{"refractory_dropped", ec.refractory_dropped},
        {"readout_delayed", ec.readout_delayed},
        {"max_readout_delay_ns", ec.max_readout_delay_ns}}},
      {"wall_s",
       {{"total", wall},
        {"render", c.render_s},
        {"emulate", c.emulate_s},
        {"aps", c.aps_s},
        {"camera_other", c.other_s},
        {"write", write_s},
        {"physics_and_control", std::max(0.0, wall - camera_work - write_s)}}},
      {"real_time_factor", wall > 0 ? sim_s / wall : 0.0},
      {"camera_real_time_factor", camera_work > 0 ? sim_s / camera_work : 0.0},
      {"events_per_wall_s", wall > 0 ? static_cast<double>(events_total) / wall : 0.0},
      {"outputs", outputs},
  };

  // Everything is put in place once all of it is complete, summary.json last.
  events_out->Close();
  if (frames_out) frames_out->Close();
  if (!labels_inline) {
    labels_csv.close();
    NOCTUA_THROW_UNLESS(!labels_csv.fail(), labels_path.string() << ": write failed");
  }
  if (video) video->release();
  WriteFilesAtomic({{staged.Path("ground_truth.jsonl"), truth_text},
                    {staged.Path("run.json"), sim::RunJson(scenario, result)},
                    {staged.Path("trajectory.csv"), sim::TrajectoryCsv(scenario, result)},
                    {staged.Path("summary.json"), summary.dump(2) + "\n"}});
  ThrowIfInterrupted();
  staged.Commit(
      {"events.h5", "events.txt", "events.aedat4", "labels.csv", "frames.h5", "video.mp4"},
      "summary.json");
  std::printf(
      "%s: %.2f s simulated, %llu events (%.0f/s), %llu frames, %llu samples (%.0f Hz), "
      "%.2fx real time -> %s\n",
      scenario.id.c_str(), sim_s, static_cast<unsigned long long>(events_total),
      sim_s > 0 ? static_cast<double>(events_total) / sim_s : 0.0,
      static_cast<unsigned long long>(frames_total), static_cast<unsigned long long>(c.samples),
      sim_s > 0 ? static_cast<double>(c.samples) / sim_s : 0.0, wall > 0 ? sim_s / wall : 0.0,
      out.c_str());
  SetExitCode(result.pass ? 0 : 1);
}

}  // namespace

void AddRenderCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "render",
      "Run a scenario with the night camera: DAVIS-240 events with labels, frames, "
      "ground truth");
  auto opts = std::make_shared<RenderOptions>();
  cmd->add_option("file", opts->input, "Scenario file (YAML, format noctua/1)")->required();
  cmd->add_option("--set", opts->sets, "Override a parameter or field: name=value (repeatable)");
  cmd->add_option("--seed", opts->seed, "Run seed (default: the file's seed)");
  cmd->add_option("--controller", opts->controller, "Replace the scenario's controller");
  cmd->add_option("--out", opts->out, "Output folder (default out/render/<scenario id>)");
  cmd->add_option("--format", opts->format, "Event file format: h5 (default), txt, aedat4");
  cmd->add_flag("--video", opts->video,
                "Also write video.mp4: events coloured by label beside the conventional frame");
  cmd->add_option("--backend", opts->backend, "GL backend: auto (default), osmesa, egl");
  cmd->add_option("--threads", opts->threads,
                  "llvmpipe rasteriser threads (default 0: render on the calling thread)");
  cmd->add_flag("--quiet", opts->quiet, "No progress on stderr");
  cmd->callback([opts] { RunRender(*opts); });
}

}  // namespace noctua::cli
