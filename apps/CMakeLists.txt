add_library(fmc_apps arg_parser.cpp cmd_fuse.cpp cmd_eval.cpp cmd_factors.cpp cmd_simulate_drift.cpp
  cmd_check_config.cpp
  cmd_replay.cpp cmd_simulate.cpp cmd_svio.cpp cmd_run.cpp run_input.cpp resource_monitor.cpp cmd_lab.cpp lab_experiment.cpp
  cmd_bag.cpp cmd_sweep.cpp sweep_spec.cpp sweep_runner.cpp svio_log.cpp run_resume.cpp run_outputs.cpp)
target_compile_definitions(fmc_apps PRIVATE FMC_SCRIPTS_DIR="${PROJECT_SOURCE_DIR}/scripts"
  FMC_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_include_directories(fmc_apps PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(fmc_apps PUBLIC fmc_graph fmc_eval fmc_sim)

add_executable(fmc-svil main.cpp)
target_link_libraries(fmc-svil PRIVATE fmc_apps)
