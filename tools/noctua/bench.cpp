// `noctua bench`: every stage's Google Benchmark cases on the real recordings, in events/s, with
// the baselines (BAF, STCF, eHarris) run in the same process on the same input.

#include <benchmark/benchmark.h>

#include <filesystem>
#include <string>
#include <vector>

#include "core/check.hpp"
#include "tools/noctua/commands.hpp"

namespace noctua::cli {

void AddBenchCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand("bench", "Measure every stage in events/s against its baselines");
  struct Options {
    std::string filter = ".";
    std::filesystem::path out = "results/bench";
    double min_time = 0.5;
    int repetitions = 1;
    bool interleave = true;
  };
  auto opts = std::make_shared<Options>();
  cmd->add_option("--filter", opts->filter, "Regular expression selecting benchmark names")
      ->capture_default_str();
  cmd->add_option("--out", opts->out, "Folder for bench.json")->capture_default_str();
  cmd->add_option("--min-time", opts->min_time, "Minimum seconds per benchmark")
      ->check(CLI::Range(0.01, 3600.0))
      ->capture_default_str();
  cmd->add_option("--repetitions", opts->repetitions, "Repetitions of each benchmark")
      ->check(CLI::Range(1, 100))
      ->capture_default_str();
  cmd->add_option("--interleave", opts->interleave,
                  "Run the repetitions of all selected benchmarks in a random interleaved order, "
                  "so that a drift of the machine's speed moves a stage and its baseline alike")
      ->capture_default_str();
  cmd->callback([opts] {
    std::filesystem::create_directories(opts->out);
    const std::filesystem::path json = opts->out / "bench.json";
    const std::filesystem::path tmp = opts->out / "bench.json.partial";
    std::vector<std::string> args = {
        "noctua bench",
        "--benchmark_filter=" + opts->filter,
        "--benchmark_min_time=" + std::to_string(opts->min_time),
        "--benchmark_repetitions=" + std::to_string(opts->repetitions),
        std::string("--benchmark_enable_random_interleaving=") +
            (opts->interleave ? "true" : "false"),
        "--benchmark_out=" + tmp.string(),
        "--benchmark_out_format=json",
        "--benchmark_counters_tabular=true",
    };
    std::vector<char*> argv;
    for (auto& a : args) argv.push_back(a.data());
    int argc = static_cast<int>(argv.size());
    benchmark::Initialize(&argc, argv.data());
    const std::size_t ran = benchmark::RunSpecifiedBenchmarks();
    benchmark::Shutdown();
    if (ran == 0) {
      std::error_code ec;
      std::filesystem::remove(tmp, ec);
      throw Error("bench: no benchmark matches --filter '" + opts->filter + "'");
    }
    std::filesystem::rename(tmp, json);
  });
}

}  // namespace noctua::cli
