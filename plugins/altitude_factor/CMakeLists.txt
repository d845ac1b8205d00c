add_library(fmc_altitude_factor MODULE altitude_factor.cpp)
target_link_libraries(fmc_altitude_factor PRIVATE fmc_factors)
set_target_properties(fmc_altitude_factor PROPERTIES PREFIX "lib" LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/plugins)
