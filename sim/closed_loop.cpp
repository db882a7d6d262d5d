#include "sim/closed_loop.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <sstream>

#include "core/check.hpp"
#include "core/random.hpp"
#include "sim/controllers.hpp"

namespace noctua::sim {
namespace {

int64_t StepsFor(double seconds, double step_s) {
  return std::max<int64_t>(1, std::llround(seconds / step_s));
}

/// Wheel odometry and a yaw-rate gyro: the true speed and yaw rate with Gaussian noise, and the
/// pose dead-reckoned from them (so it drifts as a real one does).
class OdometrySensor {
 public:
  OdometrySensor(const Scenario& s, const EgoState& ego)
      : noise_(s.ego.odometry),
        rng_(s.seed, "odometry"),
        x_(ego.x_m),
        y_(ego.y_m),
        yaw_(ego.yaw_rad) {}

  Odometry Read(int64_t t_us, const EgoState& ego) {
    Odometry o;
    o.t_us = t_us;
    o.speed_mps = ego.speed_mps * (1.0 + noise_.position_drift) +
                  (noise_.speed_sigma_mps > 0.0 ? rng_.Normal(0.0, noise_.speed_sigma_mps) : 0.0);
    o.yaw_rate_rps =
        ego.yaw_rate_rps() +
        (noise_.yaw_rate_sigma_rps > 0.0 ? rng_.Normal(0.0, noise_.yaw_rate_sigma_rps) : 0.0);
    if (last_t_us_ >= 0) {
      const double dt = static_cast<double>(t_us - last_t_us_) * 1e-6;
      yaw_ += o.yaw_rate_rps * dt;
      x_ += o.speed_mps * std::cos(yaw_) * dt;
      y_ += o.speed_mps * std::sin(yaw_) * dt;
    }
    last_t_us_ = t_us;
    o.x_m = x_;
    o.y_m = y_;
    o.yaw_rad = yaw_;
    return o;
  }

 private:
  OdometryNoise noise_;
  Rng rng_;
  double x_, y_, yaw_;
  int64_t last_t_us_ = -1;
};

}  // namespace

namespace {
ControllerSettings EffectiveController(const Scenario& scenario, const RunOptions& options) {
  ControllerSettings settings = scenario.ego.controller;
  if (!options.controller.empty() && options.controller != settings.name) {
    settings.name = options.controller;
    settings.params.clear();  // the scenario's parameters belong to its own controller
    settings.mark.path = "--controller";
  }
  return settings;
}
}  // namespace

void CheckRunnable(const Scenario& scenario, const RunOptions& options) {
  (void)MakeController(EffectiveController(scenario, options), scenario);
  const World world(scenario);
}

RunResult Run(const Scenario& scenario, const RunOptions& options) {
  const ControllerSettings settings = EffectiveController(scenario, options);
  std::unique_ptr<Controller> controller = MakeController(settings, scenario);

  World world(scenario);
  Scorer scorer(scenario);
  OdometrySensor odometry(scenario, world.ego());
  RunResult result;
  result.controller = settings.name;

  const double step = scenario.sim.step_s;
  const int64_t total_steps = StepsFor(scenario.sim.duration_s, step);
  const int64_t control_steps = StepsFor(controller->period_s(), step);
  const int64_t sample_steps = StepsFor(1.0 / scenario.sim.trajectory_rate_hz, step);
  const bool stop_on_collision =
      scenario.sim.stop_on_collision && !options.continue_after_collision;

  auto record = [&] {
    result.trajectory.push_back(
        {world.time_s(), world.ego(), {world.actors().begin(), world.actors().end()}});
  };
  record();
  if (options.observer) options.observer(world, false);
  result.end_reason = "duration";
  for (int64_t i = 0; i < total_steps; ++i) {
    if (i % control_steps == 0) {
      const int64_t t_us = std::llround(world.time_s() * 1e6);
      Truth truth{&scenario, &world.ego(), world.actors()};
      SensorData data;
      if (controller->needs_truth()) data.truth = &truth;
      const Command command = controller->Update(t_us, odometry.Read(t_us, world.ego()), data);
      scorer.OnCommand(command);
      world.Apply(command);
    }
    world.Step();
    scorer.Observe(world);
    if (options.observer) options.observer(world, false);
    if ((i + 1) % sample_steps == 0) record();
    if (stop_on_collision && !world.contacts().empty()) {
      result.end_reason = "collision";
      break;
    }
    if (scenario.sim.stop_when_stopped && world.ego().brake_mps2 > 0.0 &&
        std::abs(world.ego().speed_mps) < 0.01) {
      result.end_reason = "stopped";
      break;
    }
  }
  if (result.trajectory.back().t_s != world.time_s()) record();
  if (options.observer) options.observer(world, true);

  result.sim_time_s = world.time_s();
  result.steps = world.steps();
  result.metrics = scorer.Finish(world);
  result.criteria = EvaluateCriteria(scenario, result.metrics);
  result.pass = std::all_of(result.criteria.begin(), result.criteria.end(),
                            [](const CriterionResult& r) { return r.pass; });
  // An actor timed to start after the run's end never took part: the scenario is probably wrong.
  for (const Actor& actor : scenario.actors) {
    if (actor.path.kind == PathKind::kStatic) continue;
    const double start = ActorMotion(actor, scenario.ego).start_time_s();
    if (start >= result.sim_time_s && result.end_reason == "duration") {
      std::ostringstream w;
      w << "actor '" << actor.id << "' starts moving at " << start << " s, after the run ended at "
        << result.sim_time_s << " s (sim.duration_s)";
      result.warnings.push_back(w.str());
    }
  }
  return result;
}

namespace {

nlohmann::json Optional(const std::optional<double>& v) {
  return v ? nlohmann::json(*v) : nlohmann::json(nullptr);
}

}  // namespace

std::string RunJson(const Scenario& scenario, const RunResult& r) {
  using nlohmann::ordered_json;
  ordered_json params = ordered_json::object();
  for (const auto& [name, value] : scenario.resolved) params[name] = value;
  const RunMetrics& m = r.metrics;
  ordered_json metrics = {
      {"collision", m.collision},
      {"actor_hit", m.collision ? ordered_json(m.actor_hit) : ordered_json(nullptr)},
      {"actors_hit", m.actors_hit},
      {"impact_time_s", m.collision ? ordered_json(m.impact_time_s) : ordered_json(nullptr)},
      {"impact_speed_kph", m.impact_speed_mps * 3.6},
      {"relative_impact_speed_kph", m.relative_impact_speed_mps * 3.6},
      {"impact_point_pct", m.collision ? ordered_json(m.impact_pct) : ordered_json(nullptr)},
      {"min_distance_m", m.min_distance_m},
      {"min_distance_actor", m.min_distance_actor},
      {"min_ttc_s", Optional(m.min_ttc_s)},
      {"post_encroachment_time_s", Optional(m.pet_s)},
      {"brake_onset_s", Optional(m.brake_onset_s)},
      {"ttc_at_brake_onset_s", Optional(m.ttc_at_onset_s)},
      {"max_decel_mps2", m.max_decel_mps2},
      {"max_lateral_deviation_m", m.max_lateral_deviation_m},
      {"test_speed_kph", m.test_speed_mps * 3.6},
      {"final_speed_kph", m.final_speed_mps * 3.6},
      {"distance_m", m.distance_m},
      {"ncap_colour", std::string(ToString(m.colour))},
      {"ncap_points", m.points},
  };
  ordered_json criteria = ordered_json::array();
  for (const CriterionResult& c : r.criteria) {
    criteria.push_back({{"kind", std::string(ToString(c.criterion.kind))},
                        {"pass", c.pass},
                        {"detail", c.detail}});
  }
  ordered_json doc = {
      {"schema", "noctua/run/1"},
      {"scenario",
       {{"id", scenario.id},
        {"file", scenario.file.generic_string()},
        {"source", scenario.meta.source}}},
      {"parameters", params},
      {"seed", scenario.seed},
      {"controller", r.controller},
      {"pass", r.pass},
      {"end_reason", r.end_reason},
      {"sim_time_s", r.sim_time_s},
      {"steps", r.steps},
      {"metrics", metrics},
      {"criteria", criteria},
      {"warnings", r.warnings},
  };
  return doc.dump(2) + "\n";
}

std::string TrajectoryCsv(const Scenario& scenario, const RunResult& r) {
  std::string out =
      "t_s,ego_x_m,ego_y_m,ego_yaw_rad,ego_speed_mps,ego_accel_mps2,ego_brake_mps2,"
      "ego_steer_rad";
  for (const Actor& a : scenario.actors) {
    for (const char* col : {"_x_m", "_y_m", "_vx_mps", "_vy_mps"}) out += "," + a.id + col;
  }
  out += "\n";
  char buf[64];
  auto put = [&](double v) {
    std::snprintf(buf, sizeof buf, ",%.6f", v);
    out += buf;
  };
  for (const TrajectoryRow& row : r.trajectory) {
    std::snprintf(buf, sizeof buf, "%.6f", row.t_s);
    out += buf;
    put(row.ego.x_m);
    put(row.ego.y_m);
    put(row.ego.yaw_rad);
    put(row.ego.speed_mps);
    put(row.ego.accel_mps2);
    put(row.ego.brake_mps2);
    put(row.ego.steer_rad);
    for (const ActorState& a : row.actors) {
      put(a.x_m);
      put(a.y_m);
      put(a.vx_mps);
      put(a.vy_mps);
    }
    out += "\n";
  }
  return out;
}

std::string SummaryLine(const Scenario& scenario, const RunResult& r) {
  std::ostringstream s;
  s.setf(std::ios::fixed);
  s.precision(2);
  s << scenario.id;
  for (const auto& [name, value] : scenario.resolved) s << " " << name << "=" << value;
  const RunMetrics& m = r.metrics;
  s << " [" << r.controller << "]: ";
  if (m.collision) {
    s << "COLLISION with " << m.actor_hit << " at " << m.impact_speed_mps * 3.6 << " km/h ("
      << m.impact_pct << " % of width)";
  } else {
    s << "no collision, min distance " << m.min_distance_m << " m";
  }
  if (m.brake_onset_s) s << ", braking at " << *m.brake_onset_s << " s";
  if (m.min_ttc_s) s << ", min TTC " << *m.min_ttc_s << " s";
  s << ", " << ToString(m.colour) << ", " << (r.pass ? "PASS" : "FAIL");
  return s.str();
}

}  // namespace noctua::sim
