add_executable(atm_benchmark atm_benchmark.cpp)
target_link_libraries(atm_benchmark PRIVATE fmc_graph fmc_sim)
target_compile_definitions(atm_benchmark PRIVATE FMC_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
