find_package(GTest REQUIRED)

# Shared test helpers: the real-data folder, synthetic event generators, allocation counting.
add_library(noctua_testing STATIC
  testing/alloc_counter.cpp
  testing/cli.cpp
  testing/io_helpers.cpp
  testing/real_data.cpp
)
target_include_directories(noctua_testing PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(noctua_testing PUBLIC noctua::core noctua::io GTest::gtest PRIVATE noctua::warnings)
target_compile_definitions(noctua_testing PRIVATE
  NOCTUA_REAL_DATA_DIR="${NOCTUA_REAL_DATA_DIR}")

# noctua_add_test(<name> SOURCES ... [LIBS ...]): one GoogleTest executable per unit, one ctest.
function(noctua_add_test name)
  cmake_parse_arguments(T "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE noctua_testing GTest::gtest_main noctua::warnings ${T_LIBS})
  add_test(NAME ${name} COMMAND ${name})
  set_tests_properties(${name} PROPERTIES TIMEOUT 600)
endfunction()

if(NOCTUA_BUILD_TESTS)
  noctua_add_test(ba_filter_test SOURCES core/ba_filter_test.cpp)
  noctua_add_test(decoder_mutation_test SOURCES io/decoder_mutation_test.cpp LIBS noctua::io)
  noctua_add_test(hough_detector_test SOURCES core/hough_detector_test.cpp LIBS noctua::eval)
  noctua_add_test(lc_harris_test SOURCES core/lc_harris_test.cpp LIBS noctua::eval noctua::io)
  noctua_add_test(polygons_test SOURCES core/polygons_test.cpp)
  noctua_add_test(random_test SOURCES core/random_test.cpp)
  noctua_add_test(slicer_test SOURCES core/slicer_test.cpp)
  noctua_add_test(text_io_test SOURCES io/text_io_test.cpp LIBS noctua::io)
  noctua_add_test(prophesee_io_test SOURCES io/prophesee_io_test.cpp LIBS noctua::io)
  find_package(HDF5 REQUIRED COMPONENTS C)
  noctua_add_test(hdf5_io_test SOURCES io/hdf5_io_test.cpp LIBS noctua::io hdf5::hdf5)
  noctua_add_test(frames_io_test SOURCES io/frames_io_test.cpp LIBS noctua::io)
  noctua_add_test(aedat_io_test SOURCES io/aedat_io_test.cpp LIBS noctua::io)
  noctua_add_test(npy_io_test SOURCES io/npy_io_test.cpp LIBS noctua::io)
  find_package(nlohmann_json 3 REQUIRED)
  noctua_add_test(process_cli_test SOURCES integration/process_cli_test.cpp
                  LIBS noctua::io nlohmann_json::nlohmann_json)
  target_compile_definitions(process_cli_test PRIVATE NOCTUA_BINARY="$<TARGET_FILE:noctua>")
  add_dependencies(process_cli_test noctua)
  noctua_add_test(scenario_test SOURCES sim/scenario_test.cpp LIBS noctua::scenario)
  target_compile_definitions(scenario_test PRIVATE
    NOCTUA_SCENARIO_TEST_DATA="${CMAKE_CURRENT_SOURCE_DIR}/sim/data")
  noctua_add_test(world_test SOURCES sim/world_test.cpp LIBS noctua::world)
  noctua_add_test(event_emulator_test SOURCES sim/event_emulator_test.cpp LIBS noctua::emulator)
  noctua_add_test(davis_noise_test SOURCES sim/davis_noise_test.cpp LIBS noctua::emulator)
  noctua_add_test(aps_camera_test SOURCES sim/aps_camera_test.cpp LIBS noctua::emulator)
  noctua_add_test(gl_context_test SOURCES sim/gl_context_test.cpp LIBS noctua::render noctua_mesa_lsan)
  noctua_add_test(renderer_test SOURCES sim/renderer_test.cpp LIBS noctua::render noctua::world noctua_mesa_lsan)
  noctua_add_test(night_camera_test SOURCES sim/night_camera_test.cpp
                  LIBS noctua::camera noctua_mesa_lsan)
  noctua_add_test(closed_loop_test SOURCES sim/closed_loop_test.cpp LIBS noctua::sim)
  target_compile_definitions(closed_loop_test PRIVATE
    NOCTUA_SCENARIOS_DIR="${PROJECT_SOURCE_DIR}/scenarios")
  noctua_add_test(run_cli_test SOURCES integration/run_cli_test.cpp
                  LIBS nlohmann_json::nlohmann_json)
  target_compile_definitions(run_cli_test PRIVATE NOCTUA_BINARY="$<TARGET_FILE:noctua>"
    NOCTUA_SCENARIOS_DIR="${PROJECT_SOURCE_DIR}/scenarios")
  add_dependencies(run_cli_test noctua)
  noctua_add_test(render_cli_test SOURCES integration/render_cli_test.cpp
                  LIBS noctua::io nlohmann_json::nlohmann_json)
  target_compile_definitions(render_cli_test PRIVATE NOCTUA_BINARY="$<TARGET_FILE:noctua>"
    NOCTUA_SCENARIOS_DIR="${PROJECT_SOURCE_DIR}/scenarios")
  add_dependencies(render_cli_test noctua)
  noctua_add_test(realism_eval_test SOURCES eval/realism_eval_test.cpp LIBS noctua::eval noctua::emulator)
  noctua_add_test(filter_eval_test SOURCES eval/filter_eval_test.cpp LIBS noctua::eval noctua::io)
endif()
