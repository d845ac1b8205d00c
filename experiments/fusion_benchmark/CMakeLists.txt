add_executable(fusion_benchmark fusion_benchmark.cpp)
target_link_libraries(fusion_benchmark PRIVATE fmc_graph fmc_sim fmc_eval)
target_compile_definitions(fusion_benchmark PRIVATE FMC_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
