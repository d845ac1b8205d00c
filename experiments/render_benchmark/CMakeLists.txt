add_executable(render_benchmark render_benchmark.cpp)
target_link_libraries(render_benchmark PRIVATE fmc_sim)
target_compile_definitions(render_benchmark PRIVATE FMC_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
