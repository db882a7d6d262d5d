# Quality harnesses (ROC, corner precision/recall, detection rates) shared by `noctua eval` and tests.
add_library(noctua_eval STATIC
  eval/corner_eval.cpp
  eval/detection_eval.cpp
  eval/filter_eval.cpp
  eval/metrics.cpp
  eval/realism_eval.cpp
)
add_library(noctua::eval ALIAS noctua_eval)
target_link_libraries(noctua_eval PUBLIC noctua::core noctua::io noctua::emulator PRIVATE noctua::warnings)

# Google Benchmark cases of every stage (an object library keeps their static registrations);
# linked into `noctua bench` and, with NOCTUA_BUILD_BENCHMARKS, into the plain noctua_benchmarks runner.
find_package(benchmark REQUIRED)
add_library(noctua_bench_cases OBJECT
    bench/aps_bench.cpp
    bench/bench_data.cpp
    bench/closed_loop_bench.cpp
    bench/corner_bench.cpp
    bench/emulator_bench.cpp
    bench/filter_bench.cpp
    bench/hough_bench.cpp
    bench/night_camera_bench.cpp
    bench/pipeline_bench.cpp
    bench/render_bench.cpp
    bench/street_scene.cpp
    bench/world_bench.cpp
  )
target_link_libraries(noctua_bench_cases PUBLIC noctua::core noctua::io noctua::eval noctua::sim
                      noctua::emulator noctua::render noctua::camera
                      benchmark::benchmark PRIVATE noctua::warnings)
target_compile_definitions(noctua_bench_cases PRIVATE NOCTUA_REAL_DATA_DIR="${NOCTUA_REAL_DATA_DIR}"
                           NOCTUA_SCENARIOS_DIR="${PROJECT_SOURCE_DIR}/scenarios")
if(NOCTUA_BUILD_BENCHMARKS)
  add_executable(noctua_benchmarks bench/bench_main.cpp)
  target_link_libraries(noctua_benchmarks PRIVATE noctua_bench_cases noctua_mesa_lsan benchmark::benchmark)
endif()

# The `noctua` command line.
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(yaml-cpp REQUIRED)
# Debian's per-module OpenCV packages ship no CMake config: find the four modules noctua uses.
find_path(OPENCV_INCLUDE_DIR opencv2/core.hpp PATH_SUFFIXES opencv4 REQUIRED)
foreach(module core imgproc imgcodecs videoio)
  find_library(OPENCV_${module}_LIBRARY opencv_${module} REQUIRED)
  list(APPEND NOCTUA_OPENCV_LIBRARIES ${OPENCV_${module}_LIBRARY})
endforeach()

add_executable(noctua
  noctua/bench.cpp
  noctua/eval.cpp
  noctua/main.cpp
  noctua/panels.cpp
  noctua/params.cpp
  noctua/plot.cpp
  noctua/process.cpp
  noctua/render.cpp
  noctua/run.cpp
)
target_include_directories(noctua SYSTEM PRIVATE ${OPENCV_INCLUDE_DIR})
target_link_libraries(noctua PRIVATE noctua::core noctua::io noctua::eval noctua::sim noctua::camera noctua_bench_cases noctua_mesa_lsan
  CLI11::CLI11 nlohmann_json::nlohmann_json yaml-cpp ${NOCTUA_OPENCV_LIBRARIES} noctua::warnings)
