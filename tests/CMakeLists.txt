find_package(GTest REQUIRED)
include(GoogleTest)

add_library(fmc_test_support INTERFACE)
target_include_directories(fmc_test_support INTERFACE ${PROJECT_SOURCE_DIR})
target_compile_definitions(fmc_test_support INTERFACE
  FMC_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  FMC_SHARED_DIR="${PROJECT_SOURCE_DIR}/../shared"
  FMC_BINARY_DIR="${PROJECT_BINARY_DIR}"
  FMC_PLUGIN_DIR="${PROJECT_BINARY_DIR}/plugins")
# Per-test timeout: ASan + UBSan make the rendering and solver paths 5-10x
# slower, so the sanitized build allows three times as long.
set(FMC_TEST_TIMEOUT 300)
if(FMC_SANITIZE)
  # Tests too slow to run under the sanitizers skip there (the Release stage runs them).
  target_compile_definitions(fmc_test_support INTERFACE FMC_SANITIZED=1)
  set(FMC_TEST_TIMEOUT 900)
endif()

# fmc_add_test(NAME SOURCES... DEPS ...)
function(fmc_add_test name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS;PROPERTIES" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE fmc_test_support ${ARG_DEPS} GTest::gtest GTest::gmock GTest::gtest_main)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT ${FMC_TEST_TIMEOUT} ${ARG_PROPERTIES})
endfunction()

fmc_add_test(core_tests SOURCES core/geometry_test.cpp core/config_test.cpp core/trajectory_io_test.cpp core/euroc_calibration_test.cpp core/order_statistic_test.cpp DEPS fmc_core)
fmc_add_test(factor_tests SOURCES factors/factor_jacobian_test.cpp factors/registry_test.cpp factors/measurement_codec_test.cpp factors/imu_preintegration_test.cpp factors/imu_preintegration_euroc_test.cpp
  factors/tag_photometric_factor_test.cpp DEPS fmc_factors fmc_sim fmc_frontends fmc_eval)
add_dependencies(factor_tests fmc_altitude_factor)
fmc_add_test(graph_tests SOURCES graph/factor_graph_test.cpp graph/global_pose_graph_test.cpp graph/atm_estimator_test.cpp graph/joint_tag_estimator_test.cpp graph/marginalization_test.cpp graph/gyro_bias_alignment_test.cpp graph/sliding_window_estimator_test.cpp graph/svio_health_test.cpp graph/svio_real_data_test.cpp graph/svio_start_test.cpp graph/svio_frame_stream_test.cpp graph/tag_search_test.cpp DEPS fmc_graph fmc_sim fmc_eval)
add_dependencies(graph_tests fmc_altitude_factor)
fmc_add_test(eval_tests SOURCES eval/trajectory_metrics_test.cpp DEPS fmc_eval)
fmc_add_test(app_tests SOURCES apps/bag_test.cpp apps/cli_test.cpp apps/lab_results_test.cpp apps/run_input_test.cpp apps/run_resume_test.cpp apps/run_test.cpp apps/sweep_test.cpp DEPS fmc_core fmc_apps
  PROPERTIES FIXTURES_REQUIRED run_flight)
add_dependencies(app_tests fmc-svil fmc_altitude_factor)
target_compile_definitions(app_tests PRIVATE FMC_CLI="$<TARGET_FILE:fmc-svil>")
# The Run tests share one rendered flight (tests/apps/run_test.cpp renders it
# once per build). This test renders it before any of them starts, so two run
# side by side by ctest do not both render it (2.7 min each under the
# sanitizers) while the other tests use the other slot.
add_test(NAME app_tests_render_run_flight COMMAND app_tests --gtest_filter=Run.FolderWithoutImuNamesTheFile)
set_tests_properties(app_tests_render_run_flight PROPERTIES FIXTURES_SETUP run_flight TIMEOUT ${FMC_TEST_TIMEOUT})

find_package(Python3 COMPONENTS Interpreter REQUIRED)
add_test(NAME eval_matches_evo_reference
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/eval/eval_matches_evo.py $<TARGET_FILE:fmc-svil>
          ${PROJECT_SOURCE_DIR}/../shared)
set_tests_properties(eval_matches_evo_reference PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300)
fmc_add_test(sim_tests SOURCES sim/flight_imu_test.cpp sim/fault_injection_test.cpp DEPS fmc_sim)
fmc_add_test(frontend_tests SOURCES frontends/mcap_test.cpp frontends/rosbag2_test.cpp frontends/ros2_messages_test.cpp frontends/euroc_dataset_test.cpp frontends/image_decoder_test.cpp frontends/ros_bag_test.cpp frontends/tag_detector_test.cpp frontends/tag_pose_test.cpp frontends/tag_edge_refiner_test.cpp frontends/stereo_klt_tracker_test.cpp frontends/stationary_initializer_test.cpp frontends/pnp_test.cpp frontends/triangulation_test.cpp frontends/stereo_epipolar_test.cpp frontends/imu_spike_filter_test.cpp DEPS fmc_frontends fmc_sim ZLIB::ZLIB PkgConfig::SQLITE3)
fmc_add_test(render_tests SOURCES sim/render_test.cpp sim/ray_box_test.cpp DEPS fmc_sim)
fmc_add_test(simulation_tests SOURCES sim/flight_simulation_test.cpp DEPS fmc_sim fmc_frontends)
add_test(NAME bag_lists_with_python_rosbag
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/frontends/bag_lists_with_python_rosbag.py
          $<TARGET_FILE:fmc-svil> ${PROJECT_SOURCE_DIR} ${PROJECT_BINARY_DIR})
set_tests_properties(bag_lists_with_python_rosbag PROPERTIES TIMEOUT 300)
if(NOT FMC_SANITIZE)
  # The sweep on a local single-node Slurm (skipped, exit 77, where Slurm cannot start).
  add_test(NAME sweep_runs_as_a_slurm_job_array
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/apps/sweep_slurm_test.sh $<TARGET_FILE:fmc-svil>
            ${PROJECT_SOURCE_DIR} ${PROJECT_BINARY_DIR}/test_data)
  set_tests_properties(sweep_runs_as_a_slurm_job_array PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 400)
endif()
add_test(NAME plot_sweep_summarises_results
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/apps/plot_sweep_test.py
          ${PROJECT_SOURCE_DIR} ${PROJECT_BINARY_DIR}/test_data)
set_tests_properties(plot_sweep_summarises_results PROPERTIES TIMEOUT 120)
add_test(NAME table5_bound_matches_closed_form
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/experiments/table5_bound_test.py
          ${PROJECT_SOURCE_DIR} ${PROJECT_BINARY_DIR}/test_data)
set_tests_properties(table5_bound_matches_closed_form PROPERTIES TIMEOUT 60)
