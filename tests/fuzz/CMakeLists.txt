# libFuzzer targets for the readers of outside data (scripts/fuzz builds and
# runs them; FMC_FUZZ=ON with clang instruments the libraries for coverage
# and ASan + UBSan).
foreach(target fuzz_image fuzz_ros2_messages fuzz_delimited_files fuzz_config fuzz_mcap)
  add_executable(${target} ${target}.cpp)
  target_link_libraries(${target} PRIVATE fmc_frontends fmc_core)
  if(target STREQUAL fuzz_config)
    target_link_libraries(${target} PRIVATE fmc_sim)  # the fault plan reader
  endif()
  target_link_options(${target} PRIVATE -fsanitize=fuzzer)
endforeach()
