#include "tools/noctua/params.hpp"

#include <yaml-cpp/yaml.h>

#include <limits>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <utility>

#include "core/check.hpp"

namespace noctua::cli {
namespace {

// The field lists: one per Params struct, used by loading and by the JSON writer alike.
template <class V>
void VisitFields(CorrelationFilter::Params& p, V& v) {
  v("window", p.window);
  v("k", p.k);
  v("dt_us", p.dt_us);
  v("polarity_aware", p.polarity_aware);
  v("first_event_passes", p.first_event_passes);
}

template <class V>
void VisitFields(Slicer::Params& p, V& v) {
  v("events_per_slice", p.events_per_slice);
  v("min_events", p.min_events);
  v("max_events", p.max_events);
  v("reference_speed_px_s", p.reference_speed_px_s);
  v("speed_smoothing", p.speed_smoothing);
  v("min_duration_us", p.min_duration_us);
  v("max_duration_us", p.max_duration_us);
  v("emit_empty", p.emit_empty);
}

template <class V>
void VisitFields(HoughDetector::Params& p, V& v) {
  v("time_scale_px_per_ms", p.time_scale_px_per_ms);
  v("cell_px", p.cell_px);
  v("local_sampling", p.local_sampling);
  v("sample_radius_px", p.sample_radius_px);
  v("min_sample_distance_px", p.min_sample_distance_px);
  v("triples_per_event", p.triples_per_event);
  v("min_triples", p.min_triples);
  v("max_triples", p.max_triples);
  v("min_triple_sine", p.min_triple_sine);
  v("theta_bins", p.theta_bins);
  v("phi_bins", p.phi_bins);
  v("rho_bin_px", p.rho_bin_px);
  v("min_votes", p.min_votes);
  v("inlier_tol_px", p.inlier_tol_px);
  v("polarity_planes", p.polarity_planes);
  v("refine_iterations", p.refine_iterations);
  v("min_plane_inliers", p.min_plane_inliers);
  v("min_object_events", p.min_object_events);
  v("grow", p.grow);
  v("grow_min_cell_events", p.grow_min_cell_events);
  v("coherent_min_cell_inliers", p.coherent_min_cell_inliers);
  v("min_cell_density", p.min_cell_density);
  v("max_objects", p.max_objects);
  v("max_rounds", p.max_rounds);
  v("max_dropped_in_a_row", p.max_dropped_in_a_row);
  v("merge_fragments", p.merge_fragments);
  v("merge_angle_deg", p.merge_angle_deg);
  v("merge_speed_ratio", p.merge_speed_ratio);
  v("merge_gap_px", p.merge_gap_px);
  v("merge_polarity_purity", p.merge_polarity_purity);
  v("velocity", p.velocity);
  v("flow_samples", p.flow_samples);
  v("flow_radius_px", p.flow_radius_px);
  v("flow_min_neighbours", p.flow_min_neighbours);
  v("flow_normal_reach_px", p.flow_normal_reach_px);
  v("seed", p.seed);
}

template <class V>
void VisitFields(LcHarris::Params& p, V& v) {
  v("window", p.window);
  v("recent", p.recent);
  v("score", p.score);
  v("threshold", p.threshold);
  v("corrected_k", p.corrected_k);
  v("corrected_max_transitions", p.corrected_max_transitions);
  v("per_polarity", p.per_polarity);
}

template <class V>
void VisitFields(PipelineParams& p, V& v) {
  v.Section("filter", p.filter);
  v.Section("slicer", p.slicer);
  v.Section("detector", p.detector);
  v.Section("corners", p.corners);
  v("detect_corners", p.detect_corners);
  v("adapt_slices", p.adapt_slices);
}

const std::map<std::string, VelocityMethod>& VelocityNames() {
  static const std::map<std::string, VelocityMethod> names = {
      {"normal_flow", VelocityMethod::kNormalFlow},
      {"position_over_time", VelocityMethod::kPositionOverTime},
      {"plane_normal", VelocityMethod::kPlaneNormal}};
  return names;
}
const std::map<std::string, LcScore>& ScoreNames() {
  static const std::map<std::string, LcScore> names = {{"paper", LcScore::kPaperLiteral},
                                                       {"corrected", LcScore::kCorrected}};
  return names;
}

template <class E>
std::string NameOf(const std::map<std::string, E>& names, E value) {
  for (const auto& [name, v] : names) {
    if (v == value) return name;
  }
  return "?";
}

template <class E>
std::string Choices(const std::map<std::string, E>& names) {
  std::string out;
  for (const auto& [name, v] : names) out += (out.empty() ? "" : ", ") + name;
  return out;
}

/// Reads a YAML mapping into the visited fields; every key must be a known field.
class YamlReader {
 public:
  YamlReader(std::string file, YAML::Node node, std::string path)
      : file_(std::move(file)), node_(std::move(node)), path_(std::move(path)) {
    if (!node_.IsMap()) Fail(node_, "expected a mapping of field names to values");
  }

  template <class T>
  void operator()(const char* name, T& field) {
    seen_.insert(name);
    const YAML::Node value = node_[name];
    if (!value) return;
    try {
      Assign(value, field, name);
    } catch (const YAML::BadConversion&) {
      Fail(value, "expected " + TypeName<T>() + ", got '" + Scalar(value) + "'", name);
    }
  }

  template <class P>
  void Section(const char* name, P& params) {
    seen_.insert(name);
    const YAML::Node value = node_[name];
    if (!value) return;
    YamlReader inner(file_, value, Join(name));
    VisitFields(params, inner);
    inner.CheckUnknown();
  }

  void CheckUnknown() const {
    std::map<std::string, int> lines;  // each key's first line
    for (const auto& kv : node_) {
      const std::string key = kv.first.as<std::string>();
      const auto [first, fresh] = lines.emplace(key, kv.first.Mark().line + 1);
      if (!fresh) {
        Fail(kv.first, "duplicate key (first given on line " + std::to_string(first->second) + ")",
             key);
      }
      if (seen_.count(key) == 0) {
        std::string known;
        for (const auto& s : seen_) known += (known.empty() ? "" : ", ") + s;
        Fail(kv.first, "unknown field (expected one of: " + known + ")", key);
      }
    }
  }

 private:
  template <class T>
  static std::string TypeName() {
    if constexpr (std::is_same_v<T, bool>) {
      return "true or false";
    } else if constexpr (std::is_integral_v<T>) {
      return "an integer in " + std::to_string(std::numeric_limits<T>::min()) + ".." +
             std::to_string(std::numeric_limits<T>::max());
    } else if constexpr (std::is_floating_point_v<T>) {
      return "a number";
    } else {
      return "a value";
    }
  }
  static std::string Scalar(const YAML::Node& n) {
    return n.IsScalar() ? n.Scalar() : "<not a scalar>";
  }

  template <class T>
  void Assign(const YAML::Node& value, T& field, const std::string& name) {
    if constexpr (std::is_same_v<T, VelocityMethod> || std::is_same_v<T, LcScore>) {
      const auto& names = [] {
        if constexpr (std::is_same_v<T, VelocityMethod>) {
          return VelocityNames();
        } else {
          return ScoreNames();
        }
      }();
      const std::string s = value.as<std::string>();
      const auto it = names.find(s);
      if (it == names.end()) {
        Fail(value, "expected one of " + Choices(names) + ", got '" + s + "'", name);
      }
      field = it->second;
    } else if constexpr (std::is_same_v<T, std::optional<double>>) {
      if (value.IsNull()) {
        field.reset();
      } else {
        field = value.as<double>();
      }
    } else if constexpr (std::is_unsigned_v<T> && !std::is_same_v<T, bool>) {
      const auto v = value.as<long long>();
      if (v < 0 || static_cast<unsigned long long>(v) > std::numeric_limits<T>::max()) {
        Fail(value,
             "expected an integer in 0.." + std::to_string(std::numeric_limits<T>::max()) +
                 ", got " + std::to_string(v),
             name);
      }
      field = static_cast<T>(v);
    } else {
      field = value.as<T>();
    }
  }

  [[noreturn]] void Fail(const YAML::Node& at, const std::string& what,
                         const std::string& field = "") const {
    const YAML::Mark m = at.Mark();
    const std::string name = field.empty() ? path_ : Join(field);
    throw Error(file_ + ":" + std::to_string(m.line + 1) + ":" + std::to_string(m.column + 1) +
                ": " + (name.empty() ? "" : name + ": ") + what);
  }
  [[nodiscard]] std::string Join(const std::string& name) const {
    return path_.empty() ? name : path_ + "." + name;
  }

  std::string file_;
  YAML::Node node_;
  std::string path_;
  std::set<std::string> seen_;
};

class JsonWriter {
 public:
  explicit JsonWriter(nlohmann::json& out) : out_(out) {}
  template <class T>
  void operator()(const char* name, T& field) {
    if constexpr (std::is_same_v<T, VelocityMethod>) {
      out_[name] = NameOf(VelocityNames(), field);
    } else if constexpr (std::is_same_v<T, LcScore>) {
      out_[name] = NameOf(ScoreNames(), field);
    } else if constexpr (std::is_same_v<T, std::optional<double>>) {
      out_[name] = field ? nlohmann::json(*field) : nlohmann::json(nullptr);
    } else {
      out_[name] = field;
    }
  }
  template <class P>
  void Section(const char* name, P& params) {
    nlohmann::json inner = nlohmann::json::object();
    JsonWriter w(inner);
    VisitFields(params, w);
    out_[name] = inner;
  }

 private:
  nlohmann::json& out_;
};

/// A stage's Validate() message ("Slicer::Params.max_duration_us = ...: expected ...") in the
/// parameter file's terms: the field's YAML path, and its line and column where the file gives it.
std::string ValidationMessage(const std::string& file, const YAML::Node& root,
                              const std::string& what) {
  static constexpr std::pair<std::string_view, std::string_view> kStages[] = {
      {"Slicer::Params.", "slicer"},
      {"HoughDetector::Params.", "detector"},
      {"lc_harris.", "corners"},
      {"filter.", "filter"}};
  for (const auto& [prefix, section] : kStages) {
    if (what.rfind(prefix, 0) != 0) continue;
    const std::string rest = what.substr(prefix.size());
    const std::string field = rest.substr(0, rest.find_first_of(" :="));
    std::string where = file;
    const YAML::Node stage = root.IsMap() ? root[std::string(section)] : YAML::Node();
    if (stage && stage.IsMap()) {
      const YAML::Node value = stage[field];
      if (value) {
        where += ":" + std::to_string(value.Mark().line + 1) + ":" +
                 std::to_string(value.Mark().column + 1);
      }
    }
    return where + ": " + std::string(section) + "." + rest;
  }
  return file + ": " + what;
}

}  // namespace

void LoadPipelineParams(const std::filesystem::path& yaml, PipelineParams& params) {
  YAML::Node root;
  try {
    root = YAML::LoadFile(yaml.string());
  } catch (const YAML::BadFile&) {
    throw Error(yaml.string() + ": cannot read the parameter file");
  } catch (const YAML::ParserException& e) {
    throw Error(yaml.string() + ":" + std::to_string(e.mark.line + 1) + ":" +
                std::to_string(e.mark.column + 1) + ": YAML syntax error: " + e.msg);
  }
  if (root.IsNull()) return;
  YamlReader reader(yaml.string(), root, "");
  VisitFields(params, reader);
  reader.CheckUnknown();
  try {
    params.Validate();
  } catch (const Error& e) {
    throw Error(ValidationMessage(yaml.string(), root, e.what()));
  }
}

nlohmann::json PipelineParamsJson(const PipelineParams& params) {
  nlohmann::json out = nlohmann::json::object();
  PipelineParams copy = params;
  JsonWriter writer(out);
  VisitFields(copy, writer);
  return out;
}

}  // namespace noctua::cli
