// `noctua eval`: the quality harnesses, writing their tables and plots under results/.

#include <algorithm>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>

#include "core/check.hpp"
#include "core/io/event_reader.hpp"
#include "tools/eval/corner_eval.hpp"
#include "tools/eval/detection_eval.hpp"
#include "tools/eval/filter_eval.hpp"
#include "tools/eval/realism_eval.hpp"
#include "tools/noctua/commands.hpp"
#include "tools/noctua/plot.hpp"

namespace noctua::cli {
namespace {

nlohmann::json CurvesJson(const std::vector<eval::FilterCurve>& curves) {
  nlohmann::json out = nlohmann::json::array();
  for (const auto& c : curves) {
    nlohmann::json points = nlohmann::json::array();
    // A filter's points are swept over dt, the oracle's over the least support kept.
    for (const auto& p : c.points)
      points.push_back(
          {{c.oracle ? "min_support" : "dt_us", p.param}, {"fpr", p.fpr}, {"tpr", p.tpr}});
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
                   {"labelled", c.labelled},
                   {"own_noise_events", c.own_noise_events},
                   {"oracle", c.oracle},
                   {"oracle_dt_us", c.oracle ? c.filter.dt_us : int64_t{0}},
                   {"points", points}});
  }
  return out;
}

void PlotRoc(const std::filesystem::path& png, const std::vector<eval::FilterCurve>& curves,
             const std::string& recording) {
  std::vector<PlotSpec> specs;
  std::vector<std::vector<Series>> panels;
  const int colors[] = {0xD62728, 0x1F77B4, 0x2CA02C, 0x9467BD, 0x7F7F7F};  // the oracle grey
  // One panel per noise rate of the recording, in increasing order (0: as recorded).
  std::vector<double> rates;
  for (const auto& c : curves) {
    if (c.recording == recording && std::find(rates.begin(), rates.end(), c.rate_hz) == rates.end())
      rates.push_back(c.rate_hz);
  }
  std::sort(rates.begin(), rates.end());
  for (double rate : rates) {
    PlotSpec spec;
    spec.title = recording + ", " +
                 (rate > 0.0 ? std::to_string(static_cast<int>(rate)) + " Hz/px noise"
                             : std::string("as recorded"));
    spec.x_label = "FPR (noise kept)";
    spec.y_label = "TPR (signal kept)";
    std::vector<Series> series;
    int ci = 0;
    for (const char* name :
         {"knn9 k=2", "knn9 k=4 pol", "stcf k=2", "baf", eval::kSupportOracleName}) {
      for (const auto& c : curves) {
        if (c.recording != recording || c.rate_hz != rate || c.filter_name != name) continue;
        Series s;
        char label[64];
        std::snprintf(label, sizeof label, "%s AUC %.3f", c.oracle ? "oracle" : name, c.auc);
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
      "filter",
      "ROC of the denoising filters on recordings with injected shot noise (and on a simulated "
      "run's own labels)");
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
    const bool any_labelled = std::any_of(curves.begin(), curves.end(),
                                          [](const eval::FilterCurve& c) { return c.labelled; });
    std::string md = "# Denoising ROC\n\nSeeded shot noise (seed " + std::to_string(opts->seed) +
                     ") injected into the recordings; a recording's own events are the signal";
    md += any_labelled ? ", except in a file that labels its events (a simulated run): there its "
                         "events labelled signal are the signal and its shot, leak and hot events "
                         "count as noise beside the injected ones, and one with such noise is also "
                         "scored as recorded, with nothing injected. The means over recordings "
                         "take the labelled and unlabelled ones together."
                       : ".";
    md += " Each filter is swept over dt = 0.1 ms .. 1 s.";
    if (options.support_oracle) {
      md += std::string(" The row `") + eval::kSupportOracleName +
            "` is not a filter but an oracle reference: each event scored by the number of signal "
            "events (itself "
            "excepted) within 9x9 pixels and dt before or after it, either polarity or its own, "
            "at the dt and polarity of largest AUC. It knows the labels and the future, which no "
            "filter does; what it still misses are signal events with no signal near them and "
            "injected events that land on the signal.";
    }
    md += "\n\n## Mean over recordings\n\n" + eval::FilterRocSummaryMarkdown(curves) +
          "\n## Per recording\n" + eval::FilterRocMarkdown(curves);
    // The table, the curves and the plot are moved into place together, once all are written.
    StagedOutputs staged(opts->out);
    WriteFileAtomic(staged.Path("filter_roc.md"), md);
    WriteFileAtomic(staged.Path("filter_roc.json"), CurvesJson(curves).dump(1));
    if (!curves.empty()) {
      // The moving arm of the pick task is the closest to an obstacle seen by a still camera;
      // without it, the first recording with noise of its own (a simulated night), else the
      // first.
      std::string shown = curves.front().recording;
      const auto own = std::find_if(curves.begin(), curves.end(), [](const eval::FilterCurve& c) {
        return c.own_noise_events > 0;
      });
      if (own != curves.end()) shown = own->recording;
      for (const auto& c : curves) {
        if (c.recording.find("pick") != std::string::npos) shown = c.recording;
      }
      PlotRoc(staged.Path("filter_roc.png"), curves, shown);
    }
    staged.Commit({"filter_roc.png"}, "");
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

nlohmann::json HistogramJson(const eval::LogHistogram& h) {
  return {{"edges", h.edges}, {"counts", h.counts},        {"below", h.below},
          {"above", h.above}, {"fraction", h.Fractions()}, {"ccdf_at_edges", h.Ccdf()}};
}

nlohmann::json RealismJson(const eval::RealismReport& report, const eval::RealismOptions& o) {
  nlohmann::json rows = nlohmann::json::array();
  for (const auto& r : report.rows) {
    nlohmann::json row = {{"kind", r.kind}, {"source", r.source}, {"region", r.region}};
    if (!r.has_stats) {
      row["reference_rate_hz_per_pixel"] = r.reference_rate_hz;
      rows.push_back(row);
      continue;
    }
    const auto& s = r.stats;
    row.update({{"pixels", s.pixels},
                {"duration_s", s.duration_s},
                {"events", s.events},
                {"on_events", s.on_events},
                {"off_events", s.off_events},
                {"mean_rate_hz", s.mean_rate_hz},
                {"median_rate_hz", s.median_rate_hz},
                {"on_off_ratio", s.off_events > 0 ? nlohmann::json(s.on_off_ratio) : nullptr},
                {"silent_fraction", s.silent_fraction},
                {"hot_pixels", s.hot_pixels},
                {"hot_threshold_hz", s.hot_threshold_hz},
                {"intervals", s.intervals},
                {"iei_median_s", s.intervals > 0 ? nlohmann::json(s.iei_median_s) : nullptr},
                {"rate_histogram_hz", HistogramJson(s.rate_hist)},
                {"iei_histogram_s", HistogramJson(s.iei_hist)}});
    if (r.kind == "simulated") {
      row["events_by_source"] = {{"signal", r.by_source[0]},
                                 {"shot", r.by_source[1]},
                                 {"leak", r.by_source[2]},
                                 {"hot", r.by_source[3]}};
      row["model_shot_plus_leak_hz"] = r.model_rate_hz;
    }
    rows.push_back(row);
  }
  return {{"options",
           {{"recordings", o.recordings},
            {"lux", o.lux},
            {"contrast_lux", o.contrast_lux},
            {"sim_duration_s", o.sim_duration_s},
            {"sample_interval_s", o.sample_interval_s},
            {"seed", o.seed},
            {"quiet_block_px", o.quiet.block},
            {"quiet_fraction", o.quiet.fraction},
            {"hot_factor", o.stats.hot_factor},
            {"dnd21_shot_hz", o.dnd21_shot_hz},
            {"dnd21_leak_hz", o.dnd21_leak_hz}}},
          {"rows", rows}};
}

// Per-pixel rate histogram, inter-event interval CDF and interval fraction per log bin: the
// simulated static scenes, the quiet regions of the hand-task recordings and the DND21 figures.
// The x axes reach beyond the data so that the legend (drawn at the lower right) covers no curve.
void PlotRealism(const std::filesystem::path& png, const eval::RealismReport& report,
                 const eval::RealismOptions& o) {
  struct Picked {
    const eval::RealismRow* row;
    std::string label;
    int color;
  };
  std::vector<Picked> picked;
  const int sim_colors[] = {0x08306B, 0x2171B5, 0x6BAED6, 0x9ECAE1};
  const int real_colors[] = {0xD62728, 0xFF7F0E, 0x8C564B};
  std::size_t si = 0, ri = 0;
  for (const auto& r : report.rows) {
    if (r.kind == "simulated" && r.source.starts_with("davis240-night, ") &&
        r.region.starts_with("all") && si < 4) {
      picked.push_back(
          {&r, "sim " + r.source.substr(std::string("davis240-night, ").size()), sim_colors[si++]});
    }
  }
  for (const char* name : {"idle_example", "pick_example", "screw_example"}) {
    for (const auto& r : report.rows) {
      if (r.kind == "real" && r.source == name && r.region == "quiet blocks" && ri < 3) {
        const std::string short_name(name, std::string_view(name).find('_'));
        picked.push_back({&r, short_name + " quiet", real_colors[ri++]});
      }
    }
  }
  const std::pair<double, const char*> refs[] = {{o.dnd21_shot_hz, "shot"},
                                                 {o.dnd21_leak_hz, "leak"}};
  const int ref_colors[] = {0x2CA02C, 0x9467BD};
  // Bin centres (geometric) for the histograms.
  auto centres = [](const eval::LogHistogram& h) {
    std::vector<double> c;
    for (std::size_t i = 0; i + 1 < h.edges.size(); ++i)
      c.push_back(std::sqrt(h.edges[i] * h.edges[i + 1]));
    return c;
  };
  auto cdf = [](const eval::LogHistogram& h) {
    std::vector<double> c = h.Ccdf();
    for (double& v : c) v = 1.0 - v;
    return c;
  };
  const double per_bin = 1.0 / o.stats.rate_bins_per_decade;
  char title[96];
  std::snprintf(title, sizeof title,
                "Per-pixel event rate (fraction of pixels per %.2g-decade bin)", per_bin);
  PlotSpec rate_spec{
      title, "rate per pixel (Hz)", "fraction of pixels", 1e-3, 1e7, 0.0, 0.0, true, 820, 520};
  PlotSpec cdf_spec{"Inter-event intervals, CDF pooled over the region's pixels",
                    "interval (s)",
                    "P(interval < t)",
                    1e-6,
                    1e4,
                    0.0,
                    1.0,
                    true,
                    820,
                    520};
  std::snprintf(title, sizeof title, "Inter-event intervals (fraction per %.2g-decade bin)",
                1.0 / o.stats.iei_bins_per_decade);
  PlotSpec iei_spec{title, "interval (s)", "fraction of intervals", 1e-6, 1e4, 0.0, 0.0, true, 820,
                    520};
  std::vector<Series> rate_series, cdf_series, iei_series;
  double rate_top = 0.0, iei_top = 0.0;
  for (const auto& p : picked) {
    const auto& s = p.row->stats;
    Series rs{p.label, centres(s.rate_hist), s.rate_hist.Fractions(), p.color};
    for (double y : rs.y) rate_top = std::max(rate_top, y);
    rate_series.push_back(rs);
    cdf_series.push_back({p.label, s.iei_hist.edges, cdf(s.iei_hist), p.color});
    Series is{p.label, centres(s.iei_hist), s.iei_hist.Fractions(), p.color};
    for (double y : is.y) iei_top = std::max(iei_top, y);
    iei_series.push_back(is);
  }
  rate_spec.y_max = std::ceil(rate_top * 10.0 + 0.5) / 10.0;
  iei_spec.y_max = std::ceil(iei_top * 10.0 + 0.5) / 10.0;
  const eval::LogHistogram grid =
      eval::LogHistogram::Make(o.stats.iei_min_s, o.stats.iei_max_s, o.stats.iei_bins_per_decade);
  for (std::size_t k = 0; k < 2; ++k) {
    const auto [rate, name] = refs[k];
    char label[64];
    std::snprintf(label, sizeof label, "DND21 %s %g Hz", name, rate);
    // The rate panel: a vertical line at the published rate.
    rate_series.push_back({label, {rate, rate}, {0.0, rate_spec.y_max}, ref_colors[k]});
    // The interval panels: a Poisson process at that rate, P(T < t) = 1 - exp(-r t).
    std::snprintf(label, sizeof label, "Poisson %g Hz", rate);
    Series c{label, grid.edges, {}, ref_colors[k]};
    Series d{label, centres(grid), {}, ref_colors[k]};
    for (double t : grid.edges) c.y.push_back(1.0 - std::exp(-rate * t));
    for (std::size_t i = 0; i + 1 < grid.edges.size(); ++i)
      d.y.push_back(std::exp(-rate * grid.edges[i]) - std::exp(-rate * grid.edges[i + 1]));
    cdf_series.push_back(c);
    iei_series.push_back(d);
  }
  SaveLinePlots(png, {rate_spec, cdf_spec, iei_spec}, {rate_series, cdf_series, iei_series});
}

void AddRealismEval(CLI::App& parent) {
  auto* cmd = parent.add_subcommand(
      "realism",
      "Noise statistics of the simulated dark scene against quiet regions of real recordings and "
      "the DND21 figures");
  struct Options {
    std::filesystem::path data = DefaultDataDir();
    std::filesystem::path out = "results/quality";
    uint64_t seed = 1;
    double duration_s = 20.0;
    std::vector<double> lux = eval::RealismOptions{}.lux;
  };
  auto opts = std::make_shared<Options>();
  cmd->add_option("--data", opts->data, "Folder of the real recordings")->capture_default_str();
  cmd->add_option("--out", opts->out, "Output folder")->capture_default_str();
  cmd->add_option("--seed", opts->seed, "Emulator seed")->capture_default_str();
  cmd->add_option("--duration", opts->duration_s, "Simulated sensor time (s)")
      ->capture_default_str();
  cmd->add_option("--lux", opts->lux, "Illuminances of the simulated dark scene")
      ->capture_default_str();
  cmd->callback([opts] {
    eval::RealismOptions options;
    options.data_dir = opts->data;
    options.seed = opts->seed;
    options.sim_duration_s = opts->duration_s;
    options.lux = opts->lux;
    // The command as run, with the options that differ from the defaults.
    const Options defaults;
    std::string command = "noctua eval realism";
    if (opts->data != defaults.data) command += " --data " + opts->data.string();
    if (opts->out != defaults.out) command += " --out " + opts->out.string();
    if (opts->seed != defaults.seed) command += " --seed " + std::to_string(opts->seed);
    if (opts->duration_s != defaults.duration_s) {
      std::ostringstream d;
      d << opts->duration_s;
      command += " --duration " + d.str();
    }
    if (opts->lux != defaults.lux) {
      command += " --lux";
      for (double e : opts->lux) {
        std::ostringstream d;
        d << e;
        command += " " + d.str();
      }
    }
    std::cerr << "eval realism: " << opts->lux.size() << " simulated illuminances x "
              << opts->duration_s << " s, " << options.recordings.size() << " recordings\n";
    const auto report = eval::RunRealism(options);
    const std::string md = eval::RealismMarkdown(report, options, command);
    // The plot, the table and the figures are moved into place together, once all are written.
    StagedOutputs staged(opts->out);
    PlotRealism(staged.Path("realism.png"), report, options);
    WriteFilesAtomic({{staged.Path("realism.md"), md},
                      {staged.Path("realism.json"), RealismJson(report, options).dump(1)}});
    staged.Commit({}, "");
    std::cout << eval::RealismTableMarkdown(report);
  });
}

}  // namespace

void AddEvalCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "eval", "Quality harnesses: filter ROC, corners, detection, noise realism");
  cmd->require_subcommand(1);
  AddFilterEval(*cmd);
  AddCornerEval(*cmd);
  AddDetectionEval(*cmd);
  AddRealismEval(*cmd);
}

}  // namespace noctua::cli
