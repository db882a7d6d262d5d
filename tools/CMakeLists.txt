# Quality harnesses (ROC, corner precision/recall, detection rates) shared by `noctua eval` and tests.
add_library(noctua_eval STATIC
  eval/metrics.cpp
)
add_library(noctua::eval ALIAS noctua_eval)
target_link_libraries(noctua_eval PUBLIC noctua::core noctua::io PRIVATE noctua::warnings)

if(NOCTUA_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
  # Google Benchmark cases of every stage (an object library keeps their static registrations);
  # linked into `noctua bench` and into the plain noctua_benchmarks runner.
  add_library(noctua_bench_cases OBJECT
    bench/bench_data.cpp
  )
  target_link_libraries(noctua_bench_cases PUBLIC noctua::core noctua::io noctua::eval benchmark::benchmark
                        PRIVATE noctua::warnings)
  target_compile_definitions(noctua_bench_cases PRIVATE NOCTUA_REAL_DATA_DIR="${NOCTUA_REAL_DATA_DIR}")
  add_executable(noctua_benchmarks bench/bench_main.cpp)
  target_link_libraries(noctua_benchmarks PRIVATE noctua_bench_cases benchmark::benchmark)
endif()
