// Runs every registered stage benchmark (the same cases as `noctua bench`).
#include <benchmark/benchmark.h>

BENCHMARK_MAIN();
