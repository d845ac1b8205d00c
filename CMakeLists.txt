cmake_minimum_required(VERSION 3.22)
project(fmc_svil VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

# fmc libraries are shared so that run-time factor plugins (dlopen) see the
# same registry, config and Ceres code as the fmc-svil program.
set(BUILD_SHARED_LIBS ON)
set(CMAKE_LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

option(FMC_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(FMC_BUILD_TESTS "Build the unit tests" ON)
option(FMC_BUILD_BENCHMARKS "Build the benchmarks in experiments/" ON)
option(FMC_FUZZ "Build the libFuzzer targets in tests/fuzz (clang; scripts/fuzz)" OFF)

add_compile_options(-Wall -Wextra -Wpedantic -Werror=deprecated-declarations)
# Sanitizer and fuzzer reports need file and line only: -g1 (line tables)
# after the build type's -g compiles them a third faster
# (docs/decisions/ci_sanitizer_build.md).
if(FMC_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined
                      -g1)
  add_link_options(-fsanitize=address,undefined)
endif()
if(FMC_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "FMC_FUZZ needs clang (CXX=clang++): libFuzzer is clang's")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer
                      -fno-sanitize-recover=undefined -g1)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(Ceres 2.1 REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs)
find_package(apriltag REQUIRED)
# ROS 2 bags are read and written by our own code: MCAP chunks compressed
# with Debian's libzstd and liblz4, sqlite3 bags through Debian's libsqlite3.
find_package(PkgConfig REQUIRED)
pkg_check_modules(ZSTD REQUIRED IMPORTED_TARGET libzstd)
pkg_check_modules(LZ4 REQUIRED IMPORTED_TARGET liblz4)
pkg_check_modules(SQLITE3 REQUIRED IMPORTED_TARGET sqlite3)
pkg_check_modules(DEFLATE REQUIRED IMPORTED_TARGET libdeflate)
find_package(ZLIB REQUIRED)  # CRC-32 of MCAP records

# ROS1 bag I/O through Debian's rosbag storage libraries (no ROS master). Its
# headers pull in Debian's pluginlib/class_loader (ROS 2 layout): their include
# folders are added explicitly.
add_library(fmc_rosbag INTERFACE)
foreach(dir pluginlib class_loader rcpputils rcutils ament_index_cpp)
  target_include_directories(fmc_rosbag SYSTEM INTERFACE /usr/include/${dir})
endforeach()
foreach(lib rosbag_storage roscpp_serialization rostime cpp_common console_bridge boost_filesystem)
  find_library(FMC_LIB_${lib} ${lib} REQUIRED)
  target_link_libraries(fmc_rosbag INTERFACE ${FMC_LIB_${lib}})
endforeach()

# fmc_add_library(NAME SOURCES... DEPS ...): one library per top-level folder.
function(fmc_add_library name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_library(${name} ${ARG_SOURCES})
  target_include_directories(${name} PUBLIC ${PROJECT_SOURCE_DIR})
  target_link_libraries(${name} PUBLIC ${ARG_DEPS})
endfunction()

add_subdirectory(core)
add_subdirectory(factors)
add_subdirectory(graph)
add_subdirectory(frontends)
add_subdirectory(eval)
add_subdirectory(sim)
add_subdirectory(apps)
add_subdirectory(plugins)

if(FMC_BUILD_BENCHMARKS)
  add_subdirectory(experiments)
endif()

if(FMC_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()

if(FMC_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
