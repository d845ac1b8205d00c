# libFuzzer targets for the readers of outside data (scripts/fuzz builds and
# runs them; FMC_FUZZ=ON with clang instruments the libraries for coverage
# and ASan + UBSan).
foreach(target fuzz_image fuzz_ros2_messages fuzz_delimited_files fuzz_config fuzz_mcap
               fuzz_ros1_bag fuzz_ros2_bag)
  add_executable(${target} ${target}.cpp)
  target_link_libraries(${target} PRIVATE fmc_frontends fmc_core)
  if(target STREQUAL fuzz_config)
    target_link_libraries(${target} PRIVATE fmc_sim)  # the fault plan reader
  endif()
  target_link_options(${target} PRIVATE -fsanitize=fuzzer)
endforeach()
# The seed bags of fuzz_ros1_bag and fuzz_ros2_bag (an ordinary program).
add_executable(fuzz_bag_seeds fuzz_bag_seeds.cpp)
target_link_libraries(fuzz_bag_seeds PRIVATE fmc_frontends fmc_core fmc_rosbag)
