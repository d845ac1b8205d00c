fmc_add_library(fmc_sim
  SOURCES flight_pattern.cpp flight_path.cpp imu_simulator.cpp euroc_writer.cpp drift_flight.cpp
    bridge_world.cpp bridge_renderer.cpp flight_simulation.cpp simulated_stream.cpp lab_scene.cpp
    fault_injection.cpp fault_plan.cpp render_consistency.cpp
  DEPS fmc_core fmc_frontends opencv_core opencv_imgproc opencv_imgcodecs opencv_video apriltag::apriltag)
# The renderer's floor/round become single SSE4.1 instructions (x86-64-v2, any
# x86 CPU since about 2009): ~10 % faster, the same pixels (no FMA, which would
# change the rounding; render_benchmark prints a checksum of the frames).
# -fno-semantic-interposition lets the renderer's own calls inline (no PLT).
include(CheckCXXCompilerFlag)
check_cxx_compiler_flag(-march=x86-64-v2 FMC_HAS_X86_64_V2)
if(FMC_HAS_X86_64_V2 AND CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64")
  set_source_files_properties(bridge_renderer.cpp PROPERTIES COMPILE_OPTIONS "-march=x86-64-v2;-fno-semantic-interposition")
endif()
