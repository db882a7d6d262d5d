#include "sim/scenario.hpp"

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <map>
#include <set>
#include <system_error>
#include <utility>

#include "core/check.hpp"
#include "core/random.hpp"
#include "core/types.hpp"
#include "sim/scenario_yaml.hpp"

namespace noctua::sim {

namespace {

using yaml::Entry;
using yaml::Fail;
using yaml::Loc;
using yaml::MapView;
using yaml::Node;

constexpr double kPi = 3.14159265358979323846;
constexpr double kRadPerDeg = kPi / 180.0;
constexpr double kMpsPerKph = 1.0 / 3.6;
constexpr std::string_view kFormat = "noctua/1";
constexpr std::size_t kMaxRangeValues = 10000;
constexpr double kMaxCases = 1e12;

const std::vector<std::string>& SideNames() {
  static const std::vector<std::string> names = {"nearside", "farside", "both"};
  return names;
}
const std::vector<std::string>& HeadlightNames() {
  static const std::vector<std::string> names = {"off", "low_beam", "high_beam"};
  return names;
}
const std::vector<std::string>& ActorKindNames() {
  static const std::vector<std::string> names = {"pedestrian", "parked_car", "lamp_post", "box"};
  return names;
}
const std::vector<std::string>& ClassNames() {
  static const std::vector<std::string> names = {"adult", "child"};
  return names;
}
const std::vector<std::string>& PathKindNames() {
  static const std::vector<std::string> names = {"static", "crossing", "along", "waypoints"};
  return names;
}
const std::vector<std::string>& DirectionNames() {
  static const std::vector<std::string> names = {"away", "toward"};
  return names;
}
const std::vector<std::string>& ColourNames() {
  static const std::vector<std::string> names = {"green", "yellow", "orange", "brown", "red"};
  return names;
}
const std::vector<std::string>& CriterionNames() {
  static const std::vector<std::string> names = {"no_collision", "min_ncap_colour", "no_braking",
                                                 "min_ttc"};
  return names;
}

template <class E>
std::string_view NameOf(const std::vector<std::string>& names, E value) {
  return names[static_cast<std::size_t>(value)];
}

bool IsName(std::string_view name) {
  if (name.empty()) return false;
  const auto alpha = [](char c) {
    return (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || c == '_';
  };
  if (!alpha(name.front())) return false;
  return std::all_of(name.begin(), name.end(),
                     [&](char c) { return alpha(c) || (c >= '0' && c <= '9'); });
}

/// An id names output files and CSV columns: [A-Za-z0-9][A-Za-z0-9._-]*.
bool IsId(std::string_view id) {
  const auto alnum = [](char c) {
    return (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9');
  };
  if (id.empty() || !alnum(id.front())) return false;
  return std::all_of(id.begin(), id.end(),
                     [&](char c) { return alnum(c) || c == '.' || c == '_' || c == '-'; });
}

/// Error at `node` unless `id` is a valid id.
void CheckId(const yaml::Node& node, const std::string& path, const std::string& id) {
  if (id.empty()) yaml::Fail(node.loc, path, "expected a non-empty string, got ''");
  if (!IsId(id)) {
    yaml::Fail(node.loc, path,
               "expected an id matching [A-Za-z0-9][A-Za-z0-9._-]* (letters, digits, '.', '_' "
               "and '-', starting with a letter or digit: ids name output files and CSV "
               "columns), got '" +
                   id + "'");
  }
}

std::string Child(const std::string& path, std::string_view key) {
  return path.empty() ? std::string(key) : path + "." + std::string(key);
}

std::string Index(const std::string& path, std::size_t i) {
  return path + "[" + std::to_string(i) + "]";
}

/// "line 12" for a file position, the `--set` text otherwise.
std::string Where(const Loc& loc) {
  return loc.line > 0 ? "line " + std::to_string(loc.line) : loc.source;
}

SourceMark MarkOf(const Loc& loc, std::string path) {
  return SourceMark{loc.source, loc.line, loc.column, std::move(path)};
}

/// A grid value computed as from + i * step, without the rounding noise of the sum: values within
/// 1e-9 of the grid's scale from zero become zero, the rest keep 12 significant digits.
double CleanGridValue(double value, double scale) {
  if (std::abs(value) <= 1e-9 * scale) return 0.0;
  char buf[64];
  const auto [end, ec] =
      std::to_chars(buf, buf + sizeof buf, value, std::chars_format::general, 12);
  NOCTUA_DEMAND(ec == std::errc());
  double out = value;
  std::from_chars(buf, end, out);
  return out;
}

}  // namespace

std::string SourceMark::Prefix() const {
  std::string out = file;
  if (line > 0) out += ":" + std::to_string(line) + ":" + std::to_string(column);
  if (!path.empty()) out += ": " + path;
  return out;
}

struct ScenarioFile::Document {
  struct Parameter {
    std::string name;
    Loc loc;  ///< Of its key.
  };
  struct Distribution {
    enum class Kind { kUniform, kNormal, kChoice };
    std::string name;
    Kind kind = Kind::kUniform;
    double a = 0.0;                    ///< Uniform: min; normal: mean.
    double b = 0.0;                    ///< Uniform: max; normal: sigma.
    std::optional<double> min, max;    ///< Normal: clamp bounds.
    std::vector<std::string> values;   ///< Choice.
    std::optional<std::string> fixed;  ///< Set by `--set name=value`: no sampling.
  };

  std::string name;  ///< File name in messages.
  Node root;         ///< With the field overrides applied.
  std::vector<Parameter> parameters;
  std::vector<Distribution> distributions;
  bool distributions_first = false;  ///< The distributions section comes before the parameters.
};

namespace {

using Document = ScenarioFile::Document;

// ---------------------------------------------------------------------------------------------
// Overrides

struct PathStep {
  bool is_index = false;
  std::string key;
  std::size_t index = 0;
};

std::vector<PathStep> ParseFieldPath(const std::string& key, const Loc& at) {
  const auto bad = [&]() {
    Fail(at, "",
         "bad field path '" + key +
             "' (expected names separated by '.', list indices in brackets: actors[0].x_m)");
  };
  std::vector<PathStep> steps;
  std::size_t i = 0;
  while (true) {
    const std::size_t start = i;
    while (i < key.size() && key[i] != '.' && key[i] != '[' && key[i] != ']') ++i;
    if (i == start) bad();
    steps.push_back(PathStep{false, key.substr(start, i - start), 0});
    while (i < key.size() && key[i] == '[') {
      const std::size_t digits = ++i;
      while (i < key.size() && key[i] >= '0' && key[i] <= '9') ++i;
      if (i == digits || i >= key.size() || key[i] != ']') bad();
      std::size_t index = 0;
      const auto [ptr, ec] = std::from_chars(key.data() + digits, key.data() + i, index);
      if (ec != std::errc()) bad();
      steps.push_back(PathStep{true, "", index});
      ++i;
    }
    if (i == key.size()) break;
    if (key[i] != '.') bad();
    ++i;
  }
  return steps;
}

void ApplyFieldOverride(Node& root, const Override& o, const Loc& at, Node value) {
  Node* cur = &root;
  std::string shown;
  for (const PathStep& step : ParseFieldPath(o.key, at)) {
    if (step.is_index) {
      if (cur->type == Node::Type::kNull) Fail(at, "", shown + " has 0 entries");
      if (cur->type != Node::Type::kList) {
        Fail(at, "", shown + " is " + yaml::Describe(*cur) + ", not a list");
      }
      if (step.index >= cur->items.size()) {
        Fail(at, "", shown + " has " + std::to_string(cur->items.size()) + " entries");
      }
      cur = &cur->items[step.index];
      shown = Index(shown, step.index);
      continue;
    }
    if (cur->type == Node::Type::kNull) {
      cur->type = Node::Type::kMap;
      cur->loc = at;
    }
    if (cur->type != Node::Type::kMap) {
      Fail(at, "", shown + " is " + yaml::Describe(*cur) + ", not a map");
    }
    Node* next = cur->Find(step.key);
    if (next == nullptr) {
      Node empty;
      empty.loc = at;
      cur->entries.push_back(Entry{step.key, at, std::move(empty)});
      next = &cur->entries.back().value;
    }
    cur = next;
    shown = Child(shown, step.key);
  }
  *cur = std::move(value);
}

bool NamesSectionKey(const Node& root, std::string_view section, std::string_view key) {
  const Node* s = root.Find(section);
  return s != nullptr && s->type == Node::Type::kMap && s->Find(key) != nullptr;
}

// ---------------------------------------------------------------------------------------------
// Parameters and distributions

std::string ReadScalarValue(const Node& node, const std::string& path) {
  if (node.type != Node::Type::kScalar) {
    Fail(node.loc, path, "expected a scalar, got " + yaml::Describe(node));
  }
  return yaml::NormaliseScalar(node.text);
}

std::vector<std::string> ReadScalarList(const Node& node, const std::string& path) {
  if (node.type != Node::Type::kList) {
    Fail(node.loc, path, "expected a list of scalars, got " + yaml::Describe(node));
  }
  if (node.items.empty()) Fail(node.loc, path, "expected at least one value, got an empty list");
  std::vector<std::string> values;
  for (std::size_t i = 0; i < node.items.size(); ++i) {
    values.push_back(ReadScalarValue(node.items[i], Index(path, i)));
  }
  return values;
}

std::vector<std::string> ReadRangeValues(const MapView& p) {
  const double from =
      yaml::ReadNumber(p.Require("from", "a number"), p.PathOf("from"), yaml::AnyNumber());
  const Node& to_node = p.Require("to", "a number");
  const double to = yaml::ReadNumber(to_node, p.PathOf("to"), yaml::AnyNumber());
  const Node& step_node = p.Require("step", "a number > 0");
  const double step = yaml::ReadNumber(step_node, p.PathOf("step"), yaml::Above(0.0));
  if (to < from) {
    Fail(to_node.loc, p.PathOf("to"),
         "expected a number >= " + yaml::FormatNumber(from) + " (from), got " +
             yaml::Describe(to_node));
  }
  const double k = (to - from) / step;
  const double last = std::floor(k + 1e-9 * std::max(1.0, k));
  if (!(last < static_cast<double>(kMaxRangeValues))) {
    Fail(step_node.loc, p.PathOf("step"),
         "gives " + yaml::FormatNumber(last + 1) + " values (at most " +
             std::to_string(kMaxRangeValues) + ")");
  }
  const double scale = std::max({std::abs(from), std::abs(to), step});
  const auto n = static_cast<std::size_t>(last) + 1;
  std::vector<std::string> values;
  values.reserve(n);
  for (std::size_t i = 0; i < n; ++i) {
    values.push_back(
        yaml::FormatNumber(CleanGridValue(from + static_cast<double>(i) * step, scale)));
  }
  return values;
}

void ReadParameters(const Node& node, Document& doc, ScenarioFile& out) {
  if (node.type != Node::Type::kMap && node.type != Node::Type::kNull) {
    Fail(node.loc, "parameters", "expected a map of parameters, got " + yaml::Describe(node));
  }
  for (const Entry& e : node.entries) {
    const std::string path = "parameters." + e.key;
    if (!IsName(e.key)) {
      Fail(e.key_loc, path, "expected a name matching [A-Za-z_][A-Za-z0-9_]*");
    }
    const MapView p(e.value, path, {"values", "from", "to", "step", "value", "default"});
    const int forms = (p.Has("values") ? 1 : 0) +
                      (p.Has("from") || p.Has("to") || p.Has("step") ? 1 : 0) +
                      (p.Has("value") ? 1 : 0);
    if (forms != 1) {
      Fail(p.loc(), path,
           std::string(forms == 0 ? "expected " : "expected only one of ") +
               "values: [...], from/to/step or value:");
    }
    std::vector<std::string> values;
    if (const Node* v = p.Get("values")) {
      values = ReadScalarList(*v, p.PathOf("values"));
    } else if (const Node* one = p.Get("value")) {
      values = {ReadScalarValue(*one, p.PathOf("value"))};
    } else {
      values = ReadRangeValues(p);
    }
    std::string def;
    if (const Node* d = p.Get("default")) {
      def = ReadScalarValue(*d, p.PathOf("default"));
      if (std::find(values.begin(), values.end(), def) == values.end()) {
        std::string listed = values.size() <= 12 ? yaml::JoinComma(values)
                                                 : values.front() + ", ..., " + values.back();
        Fail(d->loc, p.PathOf("default"),
             "expected one of the values (" + listed + "), got " + yaml::Describe(*d));
      }
    }
    doc.parameters.push_back(Document::Parameter{e.key, e.key_loc});
    out.grid.emplace_back(e.key, std::move(values));
    out.defaults[e.key] = def;
  }
}

void ReadDistributions(const Node& node, Document& doc) {
  if (node.type != Node::Type::kMap && node.type != Node::Type::kNull) {
    Fail(node.loc, "distributions", "expected a map of distributions, got " + yaml::Describe(node));
  }
  using Kind = Document::Distribution::Kind;
  for (const Entry& e : node.entries) {
    const std::string path = "distributions." + e.key;
    if (!IsName(e.key)) {
      Fail(e.key_loc, path, "expected a name matching [A-Za-z_][A-Za-z0-9_]*");
    }
    const bool is_parameter =
        std::any_of(doc.parameters.begin(), doc.parameters.end(),
                    [&](const Document::Parameter& p) { return p.name == e.key; });
    if (is_parameter) {
      Fail(e.key_loc, path,
           "'" + e.key + "' is also a parameter (a name is a parameter or a distribution)");
    }
    if (e.value.type != Node::Type::kMap) {
      Fail(e.value.loc, path,
           "expected a map with kind: uniform, normal or choice, got " + yaml::Describe(e.value));
    }
    const Node* kind_node = e.value.Find("kind");
    if (kind_node == nullptr) {
      Fail(e.value.loc, path + ".kind", "missing (expected uniform, normal or choice)");
    }
    Document::Distribution d;
    d.name = e.key;
    d.kind = static_cast<Kind>(
        yaml::ReadChoice(*kind_node, path + ".kind", {"uniform", "normal", "choice"}));
    switch (d.kind) {
      case Kind::kUniform: {
        const MapView m(e.value, path, {"kind", "min", "max"});
        d.a = yaml::ReadNumber(m.Require("min", "a number"), m.PathOf("min"), yaml::AnyNumber());
        const Node& max = m.Require("max", "a number");
        d.b = yaml::ReadNumber(max, m.PathOf("max"), yaml::AtLeast(d.a));
        break;
      }
      case Kind::kNormal: {
        const MapView m(e.value, path, {"kind", "mean", "sigma", "min", "max"});
        d.a = yaml::ReadNumber(m.Require("mean", "a number"), m.PathOf("mean"), yaml::AnyNumber());
        d.b = yaml::ReadNumber(m.Require("sigma", "a number >= 0"), m.PathOf("sigma"),
                               yaml::AtLeast(0.0));
        if (const Node* lo = m.Get("min")) {
          d.min = yaml::ReadNumber(*lo, m.PathOf("min"), yaml::AnyNumber());
        }
        if (const Node* hi = m.Get("max")) {
          d.max = yaml::ReadNumber(*hi, m.PathOf("max"),
                                   d.min ? yaml::AtLeast(*d.min) : yaml::AnyNumber());
        }
        break;
      }
      case Kind::kChoice: {
        const MapView m(e.value, path, {"kind", "values"});
        d.values = ReadScalarList(m.Require("values", "a list of scalars"), m.PathOf("values"));
        break;
      }
    }
    doc.distributions.push_back(std::move(d));
  }
}

// ---------------------------------------------------------------------------------------------
// `${name}` substitution

struct Substitution {
  std::map<std::string, std::string> values;
  std::vector<std::string> names;  ///< In resolved order, for messages.

  [[nodiscard]] std::string Text(const Node& node, const std::string& path) const {
    const std::string& t = node.text;
    if (t.find("${") == std::string::npos) return t;
    std::string out;
    std::size_t pos = 0;
    while (true) {
      const std::size_t open = t.find("${", pos);
      if (open == std::string::npos) {
        out += t.substr(pos);
        return out;
      }
      out += t.substr(pos, open - pos);
      const std::size_t close = t.find('}', open + 2);
      if (close == std::string::npos) {
        Fail(node.loc, path, "unterminated '${' in '" + t + "' (expected ${name})");
      }
      const std::string name = t.substr(open + 2, close - open - 2);
      const auto it = values.find(name);
      if (it == values.end()) {
        Fail(node.loc, path,
             "unknown parameter '" + name + "' (" +
                 (names.empty() ? std::string("the file defines no parameters")
                                : "parameters: " + yaml::JoinComma(names)) +
                 ")");
      }
      out += it->second;
      pos = close + 1;
    }
  }

  void Apply(Node& node, const std::string& path) const {
    switch (node.type) {
      case Node::Type::kNull:
        return;
      case Node::Type::kScalar:
        node.text = Text(node, path);
        return;
      case Node::Type::kList:
        for (std::size_t i = 0; i < node.items.size(); ++i) Apply(node.items[i], Index(path, i));
        return;
      case Node::Type::kMap:
        for (Entry& e : node.entries) Apply(e.value, Child(path, e.key));
        return;
    }
  }
};

// ---------------------------------------------------------------------------------------------
// Sections

Meta ReadMeta(const Node& node) {
  Meta meta;
  const MapView m(node, "meta", {"source", "notes"});
  m.String("source", meta.source);
  m.String("notes", meta.notes);
  return meta;
}

SimSettings ReadSim(const Node& node) {
  SimSettings sim;
  const MapView m(
      node, "sim",
      {"step_s", "duration_s", "stop_on_collision", "stop_when_stopped", "trajectory_rate_hz"});
  m.Number("step_s", sim.step_s, yaml::AboveUpTo(0.0, 0.01));
  m.Number("duration_s", sim.duration_s, yaml::Above(0.0));
  m.Bool("stop_on_collision", sim.stop_on_collision);
  m.Bool("stop_when_stopped", sim.stop_when_stopped);
  if (const Node* hz = m.Get("trajectory_rate_hz")) {
    const std::string path = m.PathOf("trajectory_rate_hz");
    sim.trajectory_rate_hz = yaml::ReadNumber(*hz, path, yaml::Above(0.0));
    if (sim.trajectory_rate_hz * sim.step_s > 1.0 + 1e-12) {
      yaml::Range r = yaml::AboveUpTo(0.0, 1.0 / sim.step_s);
      r.note = "(1 / sim.step_s)";
      Fail(hz->loc, path, "expected " + r.Describe() + ", got " + yaml::Describe(*hz));
    }
  }
  // A trajectory sample every k steps: k = 1 / (trajectory_rate_hz * step_s) must be an integer.
  const double k = 1.0 / (sim.trajectory_rate_hz * sim.step_s);
  if (std::abs(k - std::round(k)) > 1e-9 * k) {
    char ratio[32];
    std::snprintf(ratio, sizeof ratio, "%.6g", k);
    const std::string both = "trajectory_rate_hz " + yaml::FormatNumber(sim.trajectory_rate_hz) +
                             " and step_s " + yaml::FormatNumber(sim.step_s) +
                             " give 1 / (trajectory_rate_hz * step_s) = " + ratio;
    if (const Node* hz = m.Get("trajectory_rate_hz")) {
      Fail(hz->loc, m.PathOf("trajectory_rate_hz"),
           "expected a rate that divides the step rate " + yaml::FormatNumber(1.0 / sim.step_s) +
               " Hz (1 / sim.step_s): " + both + ", not an integer");
    }
    const Node* step = m.Get("step_s");
    NOCTUA_DEMAND(step != nullptr);  // The defaults divide.
    Fail(step->loc, m.PathOf("step_s"),
         "expected a step that divides the trajectory sample period: the default " + both +
             ", not an integer (set sim.trajectory_rate_hz)");
  }
  return sim;
}

Environment ReadEnvironment(const Node& node) {
  Environment env;
  const MapView m(node, "environment", {"ambient_lux", "road", "street_lamps"});
  m.Number("ambient_lux", env.ambient_lux, yaml::AtLeast(0.0));
  if (const Node* r = m.Get("road")) {
    Road& road = env.road;
    const MapView v(*r, m.PathOf("road"),
                    {"lanes", "lane_width_m", "length_m", "albedo", "markings", "marking_albedo",
                     "kerb_height_m", "pavement_width_m", "parking_width_m"});
    v.Int("lanes", road.lanes, yaml::AtLeast(1.0));
    v.Number("lane_width_m", road.lane_width_m, yaml::Above(0.0));
    v.Number("length_m", road.length_m, yaml::Above(0.0));
    v.Number("albedo", road.albedo, yaml::Between(0.0, 1.0));
    v.Bool("markings", road.markings);
    v.Number("marking_albedo", road.marking_albedo, yaml::Between(0.0, 1.0));
    v.Number("kerb_height_m", road.kerb_height_m, yaml::AtLeast(0.0));
    v.Number("pavement_width_m", road.pavement_width_m, yaml::AtLeast(0.0));
    v.Number("parking_width_m", road.parking_width_m, yaml::AtLeast(0.0));
  }
  if (const Node* s = m.Get("street_lamps")) {
    StreetLamps& lamps = env.street_lamps;
    lamps.present = true;
    const MapView v(
        *s, m.PathOf("street_lamps"),
        {"side", "height_m", "spacing_m", "first_x_m", "setback_m", "on", "intensity_cd"});
    v.Enum("side", lamps.side, SideNames());
    v.Number("height_m", lamps.height_m, yaml::Above(0.0));
    v.Number("spacing_m", lamps.spacing_m, yaml::Above(0.0));
    v.Number("first_x_m", lamps.first_x_m, yaml::AnyNumber());
    v.Number("setback_m", lamps.setback_m, yaml::AtLeast(0.0));
    v.Bool("on", lamps.on);
    v.Number("intensity_cd", lamps.intensity_cd, yaml::AtLeast(0.0));
  }
  return env;
}

CameraMount ReadCamera(const Node& node, const std::string& path) {
  CameraMount cam;
  const MapView m(node, path,
                  {"preset", "mount_xyz_m", "pitch_deg", "yaw_deg", "roll_deg", "width_px",
                   "height_px", "focal_length_mm", "pixel_pitch_um", "distortion"});
  if (const Node* p = m.Get("preset")) {
    // Only one preset so far: the DAVIS-240 with a 4.5 mm lens.
    yaml::ReadChoice(*p, m.PathOf("preset"), {"davis240"});
    cam.preset = p->text;
    cam.width_px = 240;
    cam.height_px = 180;
    cam.focal_length_m = 4.5e-3;
    cam.pixel_pitch_m = 18.5e-6;
  }
  if (const Node* xyz = m.Get("mount_xyz_m")) {
    const std::string p = m.PathOf("mount_xyz_m");
    if (xyz->type != Node::Type::kList) {
      Fail(xyz->loc, p, "expected a list of 3 numbers [x, y, z], got " + yaml::Describe(*xyz));
    }
    if (xyz->items.size() != 3) {
      Fail(xyz->loc, p, "expected 3 numbers [x, y, z], got " + std::to_string(xyz->items.size()));
    }
    cam.x_m = yaml::ReadNumber(xyz->items[0], Index(p, 0), yaml::AnyNumber());
    cam.y_m = yaml::ReadNumber(xyz->items[1], Index(p, 1), yaml::AnyNumber());
    cam.z_m = yaml::ReadNumber(xyz->items[2], Index(p, 2), yaml::AnyNumber());
  }
  m.Scaled("pitch_deg", cam.pitch_rad, yaml::Between(-90.0, 90.0), kRadPerDeg);
  m.Scaled("yaw_deg", cam.yaw_rad, yaml::Between(-180.0, 180.0), kRadPerDeg);
  m.Scaled("roll_deg", cam.roll_rad, yaml::Between(-180.0, 180.0), kRadPerDeg);
  m.Int("width_px", cam.width_px, yaml::Between(1.0, kMaxSensorSide));
  m.Int("height_px", cam.height_px, yaml::Between(1.0, kMaxSensorSide));
  m.Scaled("focal_length_mm", cam.focal_length_m, yaml::Above(0.0), 1e-3);
  m.Scaled("pixel_pitch_um", cam.pixel_pitch_m, yaml::Above(0.0), 1e-6);
  if (const Node* d = m.Get("distortion")) {
    const MapView v(*d, m.PathOf("distortion"), {"k1", "k2", "p1", "p2", "k3"});
    v.Number("k1", cam.distortion[0], yaml::Between(-1.0, 1.0));
    v.Number("k2", cam.distortion[1], yaml::Between(-1.0, 1.0));
    v.Number("p1", cam.distortion[2], yaml::Between(-0.1, 0.1));
    v.Number("p2", cam.distortion[3], yaml::Between(-0.1, 0.1));
    v.Number("k3", cam.distortion[4], yaml::Between(-1.0, 1.0));
  }
  return cam;
}

ControllerSettings ReadController(const Node& node, const std::string& path) {
  ControllerSettings c;
  const MapView m(node, path, {"name", "params"});
  c.mark = MarkOf(node.loc, path);
  const Node& name = m.Require("name", "a controller name");
  c.name = yaml::ReadString(name, m.PathOf("name"));
  if (c.name.empty()) Fail(name.loc, m.PathOf("name"), "expected a controller name, got ''");
  if (const Node* params = m.Get("params")) {
    const std::string ppath = m.PathOf("params");
    if (params->type != Node::Type::kMap && params->type != Node::Type::kNull) {
      Fail(params->loc, ppath, "expected a map of name: number, got " + yaml::Describe(*params));
    }
    for (const Entry& e : params->entries) {
      const std::string epath = Child(ppath, e.key);
      c.params[e.key] = ControllerParam{yaml::ReadNumber(e.value, epath, yaml::AnyNumber()),
                                        MarkOf(e.value.loc, epath)};
    }
  }
  return c;
}

/// The numbers (and booleans, as 1 and 0) of a nested map, by dotted name below `prefix`.
void FlattenSensorValues(const Node& node, const std::string& path, const std::string& prefix,
                         std::map<std::string, ControllerParam>& out) {
  if (node.type != Node::Type::kMap) {
    Fail(node.loc, path, "expected a map of name: number, got " + yaml::Describe(node));
  }
  for (const Entry& e : node.entries) {
    const std::string epath = Child(path, e.key);
    const std::string name = prefix + "." + e.key;
    if (e.value.type == Node::Type::kMap) {
      FlattenSensorValues(e.value, epath, name, out);
    } else if (e.value.type == Node::Type::kScalar &&
               (e.value.text == "true" || e.value.text == "false")) {
      out[name] =
          ControllerParam{yaml::ReadBool(e.value, epath) ? 1.0 : 0.0, MarkOf(e.value.loc, epath)};
    } else {
      out[name] = ControllerParam{yaml::ReadNumber(e.value, epath, yaml::AnyNumber()),
                                  MarkOf(e.value.loc, epath)};
    }
  }
}

SensorSettings ReadSensor(const Node& node, const std::string& file) {
  SensorSettings sensor;
  sensor.mark = MarkOf(node.loc, "sensor");
  sensor.preset_mark = SourceMark{file, 0, 0, "sensor.preset"};
  const MapView m(node, "sensor", {"preset", "emulator", "sampling", "aps"});
  if (const Node* p = m.Get("preset")) {
    sensor.preset = yaml::ReadString(*p, m.PathOf("preset"));
    sensor.preset_mark = MarkOf(p->loc, m.PathOf("preset"));
  }
  for (const char* group : {"emulator", "sampling", "aps"}) {
    if (const Node* g = m.Get(group))
      FlattenSensorValues(*g, m.PathOf(group), group, sensor.values);
  }
  return sensor;
}

Ego ReadEgo(const Node& node, const std::string& file) {
  Ego ego;
  ego.mark = MarkOf(node.loc, "ego");
  ego.controller.mark = SourceMark{file, 0, 0, "ego.controller"};
  const MapView m(
      node, "ego",
      {"length_m", "width_m", "height_m", "mass_kg", "wheelbase_m", "speed_kph", "start_x_m",
       "start_y_m", "headlights", "camera", "controller", "actuation", "odometry"});
  m.Number("length_m", ego.length_m, yaml::Above(0.0));
  m.Number("width_m", ego.width_m, yaml::Above(0.0));
  m.Number("height_m", ego.height_m, yaml::Above(0.0));
  m.Number("mass_kg", ego.mass_kg, yaml::Above(0.0));
  m.Number("wheelbase_m", ego.wheelbase_m, yaml::Above(0.0));
  m.Scaled("speed_kph", ego.speed_mps, yaml::Between(0.0, 250.0), kMpsPerKph);
  m.Number("start_x_m", ego.start_x_m, yaml::AnyNumber());
  m.Number("start_y_m", ego.start_y_m, yaml::AnyNumber());
  m.Enum("headlights", ego.headlights, HeadlightNames());
  if (const Node* c = m.Get("camera")) ego.camera = ReadCamera(*c, m.PathOf("camera"));
  if (const Node* c = m.Get("controller")) {
    ego.controller = ReadController(*c, m.PathOf("controller"));
  }
  if (const Node* a = m.Get("actuation")) {
    Actuation& act = ego.actuation;
    const MapView v(*a, m.PathOf("actuation"),
                    {"latency_s", "max_decel_mps2", "brake_ramp_mps3", "max_steer_deg",
                     "steer_rate_dps", "max_accel_mps2"});
    v.Number("latency_s", act.latency_s, yaml::AtLeastBelow(0.0, 2.0));
    v.Number("max_decel_mps2", act.max_decel_mps2, yaml::AboveUpTo(0.0, 15.0));
    v.Number("brake_ramp_mps3", act.brake_ramp_mps3, yaml::Above(0.0));
    v.Scaled("max_steer_deg", act.max_steer_rad, yaml::AboveUpTo(0.0, 45.0), kRadPerDeg);
    v.Scaled("steer_rate_dps", act.steer_rate_rps, yaml::Above(0.0), kRadPerDeg);
    v.Number("max_accel_mps2", act.max_accel_mps2, yaml::Above(0.0));
  }
  if (const Node* o = m.Get("odometry")) {
    OdometryNoise& odo = ego.odometry;
    const MapView v(*o, m.PathOf("odometry"),
                    {"speed_sigma_mps", "yaw_rate_sigma_rps", "position_drift"});
    v.Number("speed_sigma_mps", odo.speed_sigma_mps, yaml::AtLeast(0.0));
    v.Number("yaw_rate_sigma_rps", odo.yaw_rate_sigma_rps, yaml::AtLeast(0.0));
    v.Number("position_drift", odo.position_drift, yaml::AtLeast(0.0));
  }
  return ego;
}

/// The keys each path kind takes (besides `kind`).
const std::vector<std::string>& PathKeys(PathKind kind) {
  static const std::vector<std::vector<std::string>> keys = {
      {"kind"},
      {"kind", "from", "lateral_start_m", "accel_distance_m", "speed_kph", "stop_after_m"},
      {"kind", "accel_distance_m", "speed_kph", "direction", "stop_after_m"},
      {"kind", "accel_distance_m", "waypoints"},
  };
  return keys[static_cast<std::size_t>(kind)];
}

Path ReadPath(const Node& node, const std::string& path, ActorKind actor) {
  Path out;
  const MapView m(node, path,
                  {"kind", "from", "lateral_start_m", "accel_distance_m", "speed_kph", "direction",
                   "stop_after_m", "waypoints"});
  m.Enum("kind", out.kind, PathKindNames());
  if ((actor == ActorKind::kParkedCar || actor == ActorKind::kLampPost) &&
      out.kind != PathKind::kStatic) {
    const Node* kind = m.Get("kind");
    Fail(kind->loc, m.PathOf("kind"),
         "a " + std::string(ToString(actor)) + " does not move (expected static), got " +
             yaml::Describe(*kind));
  }
  const std::vector<std::string>& keys = PathKeys(out.kind);
  for (const Entry& e : node.entries) {
    if (std::find(keys.begin(), keys.end(), e.key) == keys.end()) {
      Fail(e.key_loc, m.PathOf(e.key),
           "not used by a path of kind " + std::string(ToString(out.kind)) +
               " (it takes: " + yaml::JoinComma(keys) + ")");
    }
  }
  const double max_kph = actor == ActorKind::kPedestrian ? 40.0 : 250.0;
  m.Enum("from", out.from, SideNames());
  if (out.from == Side::kBoth) {
    const Node* from = m.Get("from");
    Fail(from->loc, m.PathOf("from"), "expected nearside or farside, got 'both'");
  }
  m.Number("lateral_start_m", out.lateral_start_m, yaml::Above(0.0));
  m.Number("accel_distance_m", out.accel_distance_m, yaml::AtLeast(0.0));
  m.Enum("direction", out.direction, DirectionNames());
  m.Number("stop_after_m", out.stop_after_m, yaml::Above(0.0));
  if (out.kind == PathKind::kCrossing || out.kind == PathKind::kAlong) {
    const yaml::Range speed = yaml::AboveUpTo(0.0, max_kph);
    out.speed_mps =
        yaml::ReadNumber(m.Require("speed_kph", speed.Describe()), m.PathOf("speed_kph"), speed) *
        kMpsPerKph;
  }
  if (out.kind == PathKind::kWaypoints) {
    const Node& list = m.Require("waypoints", "a list of at least 2 {x_m, y_m, speed_kph}");
    const std::string wpath = m.PathOf("waypoints");
    if (list.type != Node::Type::kList) {
      Fail(list.loc, wpath, "expected a list of waypoints, got " + yaml::Describe(list));
    }
    if (list.items.size() < 2) {
      Fail(list.loc, wpath,
           "expected at least 2 waypoints, got " + std::to_string(list.items.size()));
    }
    for (std::size_t i = 0; i < list.items.size(); ++i) {
      const MapView w(list.items[i], Index(wpath, i), {"x_m", "y_m", "speed_kph"});
      Waypoint p;
      p.x_m = yaml::ReadNumber(w.Require("x_m", "a number"), w.PathOf("x_m"), yaml::AnyNumber());
      p.y_m = yaml::ReadNumber(w.Require("y_m", "a number"), w.PathOf("y_m"), yaml::AnyNumber());
      if (i == 0) {
        // The start: the actor sets off from rest here; a speed given is not used.
        w.Scaled("speed_kph", p.speed_mps, yaml::Between(0.0, max_kph), kMpsPerKph);
      } else {
        const yaml::Range speed = yaml::AboveUpTo(0.0, max_kph);
        p.speed_mps = yaml::ReadNumber(w.Require("speed_kph", speed.Describe()),
                                       w.PathOf("speed_kph"), speed) *
                      kMpsPerKph;
      }
      out.waypoints.push_back(p);
    }
  }
  return out;
}

Start ReadStart(const Node& node, const std::string& path, const Path& p) {
  Start start;
  const MapView m(node, path, {"time_s", "impact_at_vehicle_width_pct", "impact_time_s"});
  const bool impact = m.Has("impact_at_vehicle_width_pct") || m.Has("impact_time_s");
  if (impact && m.Has("time_s")) {
    Fail(m.loc(), path,
         "expected either time_s or impact_at_vehicle_width_pct/impact_time_s, not both");
  }
  if (impact) {
    if (p.kind == PathKind::kStatic) {
      Fail(m.loc(), path, "an impact-timed start needs a moving path (path.kind is static)");
    }
    if (p.kind == PathKind::kWaypoints) {
      Fail(m.loc(), path,
           "an impact-timed start needs a crossing or along path (path.kind is waypoints; give "
           "it time_s)");
    }
    if (p.kind == PathKind::kAlong && !m.Has("impact_time_s")) {
      Fail(m.loc(), path,
           "an impact-timed along path needs impact_time_s (its position follows from the "
           "impact time; only a crossing can be placed at a given x_m)");
    }
    start.kind = Start::Kind::kImpact;
    m.Number("impact_at_vehicle_width_pct", start.impact_at_vehicle_width_pct,
             yaml::Between(-50.0, 150.0));
    if (m.Has("impact_time_s")) {
      m.Number("impact_time_s", start.impact_time_s, yaml::Above(0.0));
    } else {
      start.impact_time_s = 0.0;  // the actor's x_m fixes where, the ego's speed when
    }
  } else {
    m.Number("time_s", start.time_s, yaml::AtLeast(0.0));
  }
  return start;
}

Actor ReadActor(const Node& node, const std::string& path) {
  Actor a;
  const MapView m(node, path,
                  {"id", "type", "class", "height_m", "width_m", "depth_m", "clothing_albedo",
                   "albedo", "x_m", "y_m", "yaw_deg", "path", "start"});
  a.mark = MarkOf(node.loc, path);
  const Node& id = m.Require("id", "a string");
  a.id = yaml::ReadString(id, m.PathOf("id"));
  CheckId(id, m.PathOf("id"), a.id);
  a.kind = static_cast<ActorKind>(yaml::ReadChoice(
      m.Require("type", yaml::JoinOr(ActorKindNames())), m.PathOf("type"), ActorKindNames()));
  const std::string type(ToString(a.kind));
  const bool pedestrian = a.kind == ActorKind::kPedestrian;
  if (const Entry* c = m.GetEntry("class"); c != nullptr && !pedestrian) {
    Fail(c->key_loc, m.PathOf("class"), "only pedestrians have a class (this is a " + type + ")");
  }
  m.Enum("class", a.pedestrian_class, ClassNames());
  switch (a.kind) {
    case ActorKind::kPedestrian:
      if (a.pedestrian_class == PedestrianClass::kChild) {
        a.height_m = 1.154;
        a.width_m = 0.298;
        a.depth_m = 0.711;
      }
      break;
    case ActorKind::kParkedCar:
      a.height_m = 1.5;
      a.width_m = 1.8;
      a.depth_m = 4.4;
      break;
    case ActorKind::kLampPost:
      a.height_m = 5.0;
      a.width_m = 0.15;
      a.depth_m = 0.15;
      break;
    case ActorKind::kBox:
      for (const char* key : {"height_m", "width_m", "depth_m"}) {
        (void)m.Require(key, "a number > 0; a box has no default size");
      }
      break;
  }
  m.Number("height_m", a.height_m, yaml::Above(0.0));
  m.Number("width_m", a.width_m, yaml::Above(0.0));
  m.Number("depth_m", a.depth_m, yaml::Above(0.0));
  if (const Entry* e = m.GetEntry(pedestrian ? "albedo" : "clothing_albedo")) {
    Fail(e->key_loc, m.PathOf(e->key),
         pedestrian ? "a pedestrian takes clothing_albedo, not albedo"
                    : "only pedestrians have clothing_albedo; a " + type + " takes albedo");
  }
  m.Number(pedestrian ? "clothing_albedo" : "albedo", a.albedo, yaml::Between(0.0, 1.0));
  if (const Node* p = m.Get("path")) a.path = ReadPath(*p, m.PathOf("path"), a.kind);
  if (a.path.kind == PathKind::kWaypoints) {
    for (const char* key : {"x_m", "y_m"}) {
      if (const Entry* e = m.GetEntry(key)) {
        Fail(e->key_loc, m.PathOf(key),
             "a waypoints path starts at its first waypoint (leave out x_m and y_m)");
      }
    }
    a.x_m = a.path.waypoints.front().x_m;
    a.y_m = a.path.waypoints.front().y_m;
  }
  if (const Entry* e = m.GetEntry("y_m"); e != nullptr && a.path.kind == PathKind::kCrossing) {
    Fail(e->key_loc, m.PathOf("y_m"),
         "not used by a crossing path: it starts path.lateral_start_m from the ego's centreline "
         "(leave out y_m)");
  }
  m.Number("x_m", a.x_m, yaml::AnyNumber());
  m.Number("y_m", a.y_m, yaml::AnyNumber());
  m.Scaled("yaw_deg", a.yaw_rad, yaml::Between(-360.0, 360.0), kRadPerDeg);
  if (const Node* s = m.Get("start")) a.start = ReadStart(*s, m.PathOf("start"), a.path);
  if (a.start.kind == Start::Kind::kImpact && a.start.impact_time_s > 0.0) {
    if (a.path.kind == PathKind::kCrossing) {
      if (const Entry* e = m.GetEntry("x_m")) {
        Fail(e->key_loc, m.PathOf("x_m"),
             "not used by a crossing with start.impact_time_s: its crossing line follows from "
             "the impact time (leave out x_m, or leave out impact_time_s to cross at x_m)");
      }
    }
    if (a.path.kind == PathKind::kAlong) {
      for (const char* key : {"x_m", "y_m"}) {
        if (const Entry* e = m.GetEntry(key)) {
          Fail(e->key_loc, m.PathOf(key),
               "not used by an impact-timed along path: its position follows from "
               "start.impact_time_s and start.impact_at_vehicle_width_pct (leave out x_m and "
               "y_m)");
        }
      }
    }
  }
  if (a.start.kind == Start::Kind::kImpact && a.start.impact_time_s == 0.0 && !m.Has("x_m")) {
    Fail(m.Get("start")->loc, m.PathOf("start"),
         "an impact-timed start without impact_time_s needs the actor's x_m (where the impact "
         "happens)");
  }
  return a;
}

std::vector<Actor> ReadActors(const Node& node) {
  std::vector<Actor> actors;
  if (node.type == Node::Type::kNull) return actors;
  if (node.type != Node::Type::kList) {
    Fail(node.loc, "actors", "expected a list of actors, got " + yaml::Describe(node));
  }
  std::map<std::string, std::pair<Loc, std::string>> seen;  // id -> where, path
  for (std::size_t i = 0; i < node.items.size(); ++i) {
    const std::string path = Index("actors", i);
    actors.push_back(ReadActor(node.items[i], path));
    const Node* id = node.items[i].Find("id");
    const auto [it, inserted] =
        seen.emplace(actors.back().id, std::make_pair(id->loc, path + ".id"));
    if (!inserted) {
      Fail(id->loc, path + ".id",
           "duplicate actor id '" + actors.back().id + "' (also " + it->second.second + " at " +
               Where(it->second.first) + ")");
    }
  }
  return actors;
}

std::vector<Criterion> ReadCriteria(const Node& node, const std::vector<Actor>& actors) {
  std::vector<Criterion> criteria;
  if (node.type == Node::Type::kNull) return criteria;
  if (node.type != Node::Type::kList) {
    Fail(node.loc, "criteria", "expected a list of criteria, got " + yaml::Describe(node));
  }
  static const std::vector<std::vector<std::string>> keys = {
      {"kind", "with"}, {"kind", "colour"}, {"kind", "max_decel_mps2"}, {"kind", "min_s"}};
  for (std::size_t i = 0; i < node.items.size(); ++i) {
    const Node& item = node.items[i];
    const std::string path = Index("criteria", i);
    if (item.type != Node::Type::kMap) {
      Fail(item.loc, path, "expected a map with a kind, got " + yaml::Describe(item));
    }
    Criterion c;
    c.mark = MarkOf(item.loc, path);
    const Node* kind = item.Find("kind");
    if (kind == nullptr) {
      Fail(item.loc, path + ".kind", "missing (expected " + yaml::JoinOr(CriterionNames()) + ")");
    }
    c.kind = static_cast<CriterionKind>(yaml::ReadChoice(*kind, path + ".kind", CriterionNames()));
    const MapView m(item, path, keys[static_cast<std::size_t>(c.kind)]);
    switch (c.kind) {
      case CriterionKind::kNoCollision:
        if (const Node* with = m.Get("with")) {
          const std::string wpath = m.PathOf("with");
          if (with->type != Node::Type::kList) {
            Fail(with->loc, wpath, "expected a list of actor ids, got " + yaml::Describe(*with));
          }
          for (std::size_t j = 0; j < with->items.size(); ++j) {
            const Node& id_node = with->items[j];
            const std::string id = yaml::ReadString(id_node, Index(wpath, j));
            const bool known = std::any_of(actors.begin(), actors.end(),
                                           [&](const Actor& a) { return a.id == id; });
            if (!known) {
              std::vector<std::string> ids;
              for (const Actor& a : actors) ids.push_back(a.id);
              Fail(id_node.loc, Index(wpath, j),
                   "no actor has id '" + id + "' (" +
                       (ids.empty() ? std::string("there are no actors")
                                    : "actor ids: " + yaml::JoinComma(ids)) +
                       ")");
            }
            c.with.push_back(id);
          }
        }
        break;
      case CriterionKind::kMinNcapColour:
        c.colour = static_cast<NcapColour>(yaml::ReadChoice(
            m.Require("colour", yaml::JoinOr(ColourNames())), m.PathOf("colour"), ColourNames()));
        break;
      case CriterionKind::kNoBraking:
        m.Number("max_decel_mps2", c.max_decel_mps2, yaml::Above(0.0));
        break;
      case CriterionKind::kMinTtc:
        c.min_ttc_s = yaml::ReadNumber(m.Require("min_s", "a number >= 0"), m.PathOf("min_s"),
                                       yaml::AtLeast(0.0));
        break;
    }
    criteria.push_back(std::move(c));
  }
  return criteria;
}

const std::vector<std::string>& TopLevelKeys() {
  static const std::vector<std::string> keys = {
      "format", "id",          "seed", "meta",   "parameters", "distributions",
      "sim",    "environment", "ego",  "actors", "criteria",   "sensor"};
  return keys;
}

}  // namespace

// -----------------------------------------------------------------------------------------------
// Public API

std::size_t ScenarioFile::CaseCount() const {
  std::size_t n = 1;
  for (const auto& [name, values] : grid) n *= values.size();
  return n;
}

Override ParseOverride(const std::string& text) {
  const std::size_t eq = text.find('=');
  NOCTUA_THROW_UNLESS(eq != std::string::npos && eq > 0,
                      "--set '" << text
                                << "': expected key=value (a parameter name or a field "
                                   "path such as ego.speed_kph, then '=', then a value)");
  return Override{text.substr(0, eq), text.substr(eq + 1)};
}

ScenarioFile ParseScenarioText(const std::string& text, const std::string& name,
                               const std::vector<Override>& overrides) {
  auto doc = std::make_shared<Document>();
  doc->name = name;
  doc->root = yaml::Parse(text, name, true);
  Node& root = doc->root;
  if (root.type == Node::Type::kNull) {
    Fail(root.loc, "", "expected a map with format: noctua/1 and id, got an empty document");
  }
  if (root.type != Node::Type::kMap) {
    Fail(root.loc, "", "expected a map with format: noctua/1 and id, got " + yaml::Describe(root));
  }

  // Field overrides first (they may even edit the parameters); parameter fixes after the
  // parameters are read.
  std::vector<std::pair<const Override*, Node>> fixes;
  for (const Override& o : overrides) {
    NOCTUA_THROW_UNLESS(!o.key.empty(), "--set =" << o.value << ": expected a non-empty key");
    const std::string label = "--set " + o.key + "=" + o.value;
    const Loc at{label, 0, 0};
    Node value = yaml::Parse(o.value, label, false);
    value.loc = at;
    const bool plain = o.key.find_first_of(".[") == std::string::npos;
    if (plain && (NamesSectionKey(root, "parameters", o.key) ||
                  NamesSectionKey(root, "distributions", o.key))) {
      if (value.type != Node::Type::kScalar) {
        Fail(at, "", "a parameter takes one scalar value, got " + yaml::Describe(value));
      }
      fixes.emplace_back(&o, std::move(value));
    } else {
      ApplyFieldOverride(root, o, at, std::move(value));
    }
  }

  const MapView top(root, "", TopLevelKeys());
  const Node& format = top.Require("format", "'noctua/1'");
  if (yaml::ReadString(format, "format") != kFormat) {
    Fail(format.loc, "format", "expected 'noctua/1', got " + yaml::Describe(format));
  }
  ScenarioFile out;
  out.file = name;
  const Node& id = top.Require("id", "a string");
  out.id = yaml::ReadString(id, "id");
  // An id without references is checked now; one with references once they are substituted.
  if (out.id.find("${") == std::string::npos) CheckId(id, "id", out.id);
  if (const Node* seed = top.Get("seed")) out.default_seed = yaml::ReadUnsigned(*seed, "seed");

  if (const Node* p = top.Get("parameters")) ReadParameters(*p, *doc, out);
  if (const Node* d = top.Get("distributions")) ReadDistributions(*d, *doc);
  for (std::size_t i = 0; i < root.entries.size(); ++i) {
    if (root.entries[i].key == "parameters") break;
    if (root.entries[i].key == "distributions") doc->distributions_first = true;
  }

  for (auto& [o, value] : fixes) {
    const std::string fixed = yaml::NormaliseScalar(value.text);
    bool done = false;
    for (auto& [pname, values] : out.grid) {
      if (pname == o->key) {
        values = {fixed};
        out.defaults[pname] = "";
        done = true;
      }
    }
    for (Document::Distribution& d : doc->distributions) {
      if (d.name == o->key) {
        d.fixed = fixed;
        done = true;
      }
    }
    NOCTUA_DEMAND(done);
  }

  double cases = 1.0;
  for (const auto& [pname, values] : out.grid) cases *= static_cast<double>(values.size());
  if (cases > kMaxCases) {
    Fail(top.Get("parameters")->loc, "parameters",
         "the grid has " + yaml::FormatNumber(cases) + " cases (at most 1e+12)");
  }
  out.document = std::move(doc);
  return out;
}

ScenarioFile LoadScenarioFile(const std::filesystem::path& file,
                              const std::vector<Override>& overrides) {
  const std::string name = file.string();
  std::error_code ec;
  NOCTUA_THROW_UNLESS(!std::filesystem::is_directory(file, ec),
                      name << ": cannot open: " << std::generic_category().message(EISDIR));
  std::FILE* f = std::fopen(name.c_str(), "rb");
  NOCTUA_THROW_UNLESS(f != nullptr,
                      name << ": cannot open: " << std::generic_category().message(errno));
  std::string text;
  char buf[65536];
  std::size_t n = 0;
  while ((n = std::fread(buf, 1, sizeof buf, f)) > 0) text.append(buf, n);
  const bool failed = std::ferror(f) != 0;
  const int err = errno;
  std::fclose(f);
  NOCTUA_THROW_UNLESS(!failed, name << ": cannot read: " << std::generic_category().message(err));
  ScenarioFile out = ParseScenarioText(text, name, overrides);
  out.file = file;
  return out;
}

Scenario ResolveCase(const ScenarioFile& file, std::size_t index, uint64_t seed) {
  NOCTUA_THROW_UNLESS(file.document != nullptr,
                      "ResolveCase: the ScenarioFile has not been loaded");
  const Document& doc = *file.document;
  const std::size_t count = file.CaseCount();
  NOCTUA_THROW_UNLESS(index < count, doc.name << ": case " << index
                                              << " does not exist (the grid has " << count
                                              << " cases)");

  // Grid values: row-major, the last parameter fastest.
  std::vector<std::pair<std::string, std::string>> params(file.grid.size());
  std::size_t rest = index;
  for (std::size_t i = file.grid.size(); i-- > 0;) {
    const auto& [pname, values] = file.grid[i];
    params[i] = {pname, values[rest % values.size()]};
    rest /= values.size();
  }
  std::vector<std::pair<std::string, std::string>> samples;
  using Kind = Document::Distribution::Kind;
  for (const Document::Distribution& d : doc.distributions) {
    std::string value;
    if (d.fixed) {
      value = *d.fixed;
    } else {
      Rng rng(DeriveSeed(seed, "distribution/" + d.name));
      switch (d.kind) {
        case Kind::kUniform:
          value = yaml::FormatNumber(rng.Uniform(d.a, d.b));
          break;
        case Kind::kNormal: {
          double x = rng.Normal(d.a, d.b);
          if (d.min) x = std::max(x, *d.min);
          if (d.max) x = std::min(x, *d.max);
          value = yaml::FormatNumber(x);
          break;
        }
        case Kind::kChoice:
          value = d.values[rng.Below(d.values.size())];
          break;
      }
    }
    samples.emplace_back(d.name, value);
  }

  Scenario s;
  s.file = file.file;
  s.seed = seed;
  s.resolved = doc.distributions_first ? samples : params;
  const auto& second = doc.distributions_first ? params : samples;
  s.resolved.insert(s.resolved.end(), second.begin(), second.end());

  Substitution sub;
  for (const auto& [pname, value] : s.resolved) {
    sub.values[pname] = value;
    sub.names.push_back(pname);
  }
  const auto section = [&](std::string_view key) -> std::optional<Node> {
    const Node* n = doc.root.Find(key);
    if (n == nullptr) return std::nullopt;
    Node copy = *n;
    sub.Apply(copy, std::string(key));
    return copy;
  };

  if (const auto id = section("id")) {
    s.id = yaml::ReadString(*id, "id");
    CheckId(*id, "id", s.id);
  }
  if (const auto n = section("meta")) s.meta = ReadMeta(*n);
  if (const auto n = section("sim")) s.sim = ReadSim(*n);
  if (const auto n = section("environment")) s.environment = ReadEnvironment(*n);
  if (const auto n = section("ego")) {
    s.ego = ReadEgo(*n, doc.name);
  } else {
    s.ego.mark = SourceMark{doc.name, 0, 0, "ego"};
    s.ego.controller.mark = SourceMark{doc.name, 0, 0, "ego.controller"};
  }
  if (const auto n = section("actors")) s.actors = ReadActors(*n);
  if (const auto n = section("criteria")) s.criteria = ReadCriteria(*n, s.actors);
  if (const auto n = section("sensor")) {
    s.sensor = ReadSensor(*n, doc.name);
  } else {
    s.sensor.mark = SourceMark{doc.name, 0, 0, "sensor"};
    s.sensor.preset_mark = SourceMark{doc.name, 0, 0, "sensor.preset"};
  }
  return s;
}

Scenario ResolveSingle(const ScenarioFile& file, uint64_t seed) {
  NOCTUA_THROW_UNLESS(file.document != nullptr,
                      "ResolveSingle: the ScenarioFile has not been loaded");
  const Document& doc = *file.document;
  std::size_t index = 0;
  for (std::size_t i = 0; i < file.grid.size(); ++i) {
    const auto& [pname, values] = file.grid[i];
    std::size_t chosen = 0;
    if (values.size() > 1) {
      const auto def = file.defaults.find(pname);
      const Loc loc = i < doc.parameters.size() && doc.parameters[i].name == pname
                          ? doc.parameters[i].loc
                          : Loc{doc.name, 0, 0};
      if (def == file.defaults.end() || def->second.empty()) {
        Fail(loc, "parameters." + pname,
             std::to_string(values.size()) + " values and no default (choose one with --set " +
                 pname + "=VALUE, or give the parameter a default)");
      }
      const auto it = std::find(values.begin(), values.end(), def->second);
      if (it == values.end()) {
        Fail(loc, "parameters." + pname,
             "the default '" + def->second + "' is not one of its values");
      }
      chosen = static_cast<std::size_t>(it - values.begin());
    }
    index = index * values.size() + chosen;
  }
  return ResolveCase(file, index, seed);
}

std::string_view ToString(Side side) { return NameOf(SideNames(), side); }
std::string_view ToString(Headlights headlights) { return NameOf(HeadlightNames(), headlights); }
std::string_view ToString(ActorKind kind) { return NameOf(ActorKindNames(), kind); }
std::string_view ToString(PathKind kind) { return NameOf(PathKindNames(), kind); }
std::string_view ToString(NcapColour colour) { return NameOf(ColourNames(), colour); }
std::string_view ToString(CriterionKind kind) { return NameOf(CriterionNames(), kind); }

}  // namespace noctua::sim
