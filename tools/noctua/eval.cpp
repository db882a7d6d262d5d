// `noctua eval`: the quality harnesses, writing their tables and plots under results/.

#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>

#include "core/check.hpp"
#include "core/io/event_reader.hpp"
#include "tools/eval/corner_eval.hpp"
#include "tools/eval/detection_eval.hpp"
#include "tools/eval/filter_eval.hpp"
#include "tools/noctua/commands.hpp"
#include "tools/noctua/plot.hpp"

namespace noctua::cli {
namespace {

nlohmann::json CurvesJson(const std::vector<eval::FilterCurve>& curves) {
  nlohmann::json out = nlohmann::json::array();
  for (const auto& c : curves) {
    nlohmann::json points = nlohmann::json::array();
    for (const auto& p : c.points)
      points.push_back({{"dt_us", p.param}, {"fpr", p.fpr}, {"tpr", p.tpr}});
    out.push_back({{"recording", c.recording},
                   {"noise_hz_per_pixel", c.rate_hz},
                   {"filter", c.filter_name},
                   {"window", c.filter.window},
                   {"k", c.filter.k},
                   {"polarity_aware", c.filter.polarity_aware},
                   {"auc", c.auc},
                   {"tpr_at_5pct_fpr", c.tpr_at_5pct_fpr},
                   {"signal_events", c.signal_events},
                   {"noise_events", c.noise_events},
                   {"points", points}});
  }
  return out;
}

void PlotRoc(const std::filesystem::path& png, const std::vector<eval::FilterCurve>& curves,
             const std::string& recording) {
  std::vector<PlotSpec> specs;
  std::vector<std::vector<Series>> panels;
  const int colors[] = {0xD62728, 0x1F77B4, 0x2CA02C, 0x9467BD, 0xFF7F0E};
  for (double rate : {1.0, 5.0, 10.0}) {
    PlotSpec spec;
    spec.title = recording + ", " + std::to_string(static_cast<int>(rate)) + " Hz/px noise";
    spec.x_label = "FPR (noise kept)";
    spec.y_label = "TPR (signal kept)";
    std::vector<Series> series;
    int ci = 0;
    for (const char* name : {"knn9 k=2", "knn9 k=4 pol", "stcf k=2", "baf"}) {
      for (const auto& c : curves) {
        if (c.recording != recording || c.rate_hz != rate || c.filter_name != name) continue;
        Series s;
        char label[64];
        std::snprintf(label, sizeof label, "%s AUC %.3f", name, c.auc);
        s.label = label;
        s.color_bgr = colors[ci % 5];
        for (const auto& p : c.points) {
          s.x.push_back(p.fpr);
          s.y.push_back(p.tpr);
        }
        series.push_back(s);
      }
      ++ci;
    }
    specs.push_back(spec);
    panels.push_back(series);
  }
  SaveLinePlots(png, specs, panels);
}

void AddFilterEval(CLI::App& parent) {
  auto* cmd = parent.add_subcommand(
      "filter", "ROC of the denoising filters on real recordings with injected shot noise");
  struct Options {
    std::vector<std::string> recordings;
    std::filesystem::path data = DefaultDataDir();
    std::filesystem::path out = "results/quality";
    uint64_t seed = 1;
  };
  auto opts = std::make_shared<Options>();
  cmd->add_option("recordings", opts->recordings,
                  "Recordings (default: slider_depth, dynamic_rotation and the four hand tasks)");
  cmd->add_option("--data", opts->data, "Folder of the real recordings")->capture_default_str();
  cmd->add_option("--out", opts->out, "Output folder")->capture_default_str();
  cmd->add_option("--seed", opts->seed, "Noise seed")->capture_default_str();
  cmd->callback([opts] {
    eval::FilterRocOptions options;
    options.seed = opts->seed;
    options.recordings = opts->recordings;
    if (options.recordings.empty()) {
      for (const char* rel : {"davis240c_ecd_slider_depth_chunk/events.txt",
                              "davis240c_ecd_rotation_chunks/dynamic_rotation/events.txt",
                              "davis240c_edat24_hand_tasks_npy/idle_example_events.npy",
                              "davis240c_edat24_hand_tasks_npy/pick_example_events.npy",
                              "davis240c_edat24_hand_tasks_npy/place_example_events.npy",
                              "davis240c_edat24_hand_tasks_npy/screw_example_events.npy"}) {
        options.recordings.push_back((opts->data / rel).string());
      }
    }
    std::cerr << "eval filter: " << options.recordings.size() << " recordings x "
              << options.rates_hz.size() << " noise rates x " << options.filters.size()
              << " filters x " << options.dts_us.size() << " dt values\n";
    const auto curves = eval::RunFilterRoc(options);
    std::string md = "# Denoising ROC\n\nSeeded shot noise (seed " + std::to_string(opts->seed) +
                     ") injected into real DAVIS240C recordings; the recordings' own events are "
                     "the signal. Each filter is swept over dt = 0.1 ms .. 1 s.\n\n## Mean over "
                     "recordings\n\n" +
                     eval::FilterRocSummaryMarkdown(curves) + "\n## Per recording\n" +
                     eval::FilterRocMarkdown(curves);
    WriteFileAtomic(opts->out / "filter_roc.md", md);
    WriteFileAtomic(opts->out / "filter_roc.json", CurvesJson(curves).dump(1));
    if (!curves.empty()) {
      // The moving arm of the pick task is the closest to an obstacle seen by a still camera.
      std::string shown = curves.front().recording;
      for (const auto& c : curves) {
        if (c.recording.find("pick") != std::string::npos) shown = c.recording;
      }
      PlotRoc(opts->out / "filter_roc.png", curves, shown);
    }
    std::cout << eval::FilterRocSummaryMarkdown(curves);
  });
}

void AddCornerEval(CLI::App& parent) {
  auto* cmd = parent.add_subcommand(
      "corners", "Corner precision/recall on synthetic polygons; corner rates on shapes_rotation");
  struct Options {
    std::filesystem::path data = DefaultDataDir();
    std::filesystem::path out = "results/quality";
    uint64_t seed = 1;
    int scenes = 4;
  };
  auto opts = std::make_shared<Options>();
  cmd->add_option("--data", opts->data, "Folder of the real recordings")->capture_default_str();
  cmd->add_option("--out", opts->out, "Output folder")->capture_default_str();
  cmd->add_option("--seed", opts->seed, "Scene seed")->capture_default_str();
  cmd->add_option("--scenes", opts->scenes, "Synthetic scenes")->capture_default_str();
  cmd->callback([opts] {
    eval::CornerEvalOptions options;
    options.seed = opts->seed;
    options.scenes = opts->scenes;
    const auto synthetic = eval::EvaluateSyntheticCorners(options);
    Resolution res;
    const auto shapes = io::ReadAllEvents(
        opts->data / "davis240c_ecd_rotation_chunks/shapes_rotation/events.txt", {}, &res);
    const auto real = eval::EvaluateRecordingCorners(shapes, res, "shapes_rotation", options);
    const std::string md = "# Corners\n\nSeeded synthetic moving polygons (seed " +
                           std::to_string(opts->seed) + ", " + std::to_string(opts->scenes) +
                           " scenes) with exact vertex positions.\n\n" + synthetic.markdown +
                           "\n## shapes_rotation (real DAVIS240C; no ground truth)\n\n" +
                           real.markdown;
    WriteFileAtomic(opts->out / "corners.md", md);
    std::cout << md;
  });
}

void AddDetectionEval(CLI::App& parent) {
  auto* cmd = parent.add_subcommand(
      "detection", "Object detection on seeded synthetic moving objects with noise");
  struct Options {
    std::filesystem::path out = "results/quality";
    uint64_t seed = 1;
    int scenes = 12;
  };
  auto opts = std::make_shared<Options>();
  cmd->add_option("--out", opts->out, "Output folder")->capture_default_str();
  cmd->add_option("--seed", opts->seed, "Scene seed")->capture_default_str();
  cmd->add_option("--scenes", opts->scenes, "Synthetic scenes")->capture_default_str();
  cmd->callback([opts] {
    std::vector<std::pair<std::string, eval::DetectionReport>> rows;
    for (const auto& [name, velocity] : std::vector<std::pair<std::string, VelocityMethod>>{
             {"normal flow (default)", VelocityMethod::kNormalFlow},
             {"position over time", VelocityMethod::kPositionOverTime},
             {"plane normal (literal)", VelocityMethod::kPlaneNormal}}) {
      eval::DetectionEvalParams params;
      params.seed = opts->seed;
      params.scenes = opts->scenes;
      params.detector.velocity = velocity;
      rows.emplace_back(name, eval::EvaluateDetection(params));
    }
    const std::string md = "# Detection\n\nSeeded synthetic moving objects with shot noise (seed " +
                           std::to_string(opts->seed) + ", " + std::to_string(opts->scenes) +
                           " scenes), sliced and detected by the default pipeline stages.\n\n" +
                           eval::MarkdownTable(rows);
    WriteFileAtomic(opts->out / "detection.md", md);
    std::cout << md;
  });
}

}  // namespace

void AddEvalCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand("eval", "Quality harnesses: filter ROC, corners, detection");
  cmd->require_subcommand(1);
  AddFilterEval(*cmd);
  AddCornerEval(*cmd);
  AddDetectionEval(*cmd);
}

}  // namespace noctua::cli
