# noctua_core: the perception and avoidance stages. Eigen and the std library only.
add_library(noctua_core
  ba_filter.cpp
  check.cpp
  hough_detector.cpp
  lc_harris.cpp
  pipeline.cpp
  random.cpp
  slicer.cpp
  synth/noise.cpp
  synth/objects.cpp
  synth/polygons.cpp
)
add_library(noctua::core ALIAS noctua_core)
target_include_directories(noctua_core PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(noctua_core PUBLIC Eigen3::Eigen PRIVATE noctua::warnings)

add_subdirectory(io)
