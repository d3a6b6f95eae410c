cmake_minimum_required(VERSION 3.25)
project(footscan VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(FOOTSCAN_WERROR "Treat warnings as errors (CI)" OFF)
set(FOOTSCAN_SANITIZE "" CACHE STRING "Sanitizers to build with: empty, 'address,undefined' or 'thread'")
option(FOOTSCAN_BUILD_BENCHMARKS "Build the *_benchmark targets" ON)

if(FOOTSCAN_SANITIZE)
  add_compile_options(-fsanitize=${FOOTSCAN_SANITIZE} -fno-omit-frame-pointer -fno-sanitize-recover=all)
  add_link_options(-fsanitize=${FOOTSCAN_SANITIZE})
endif()

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER ${CCACHE_PROGRAM})
  set(CMAKE_C_COMPILER_LAUNCHER ${CCACHE_PROGRAM})
endif()

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(FootscanHelpers)
include(FootscanDependencies)

enable_testing()

# Layers bottom to top; each folder links only to folders before it (ARCHITECTURE.md).
add_subdirectory(core)
add_subdirectory(drivers)
add_subdirectory(capture)
add_subdirectory(calib)
add_subdirectory(recon)
add_subdirectory(fitting)
add_subdirectory(sim)
# Above the simulator: batches of sessions (pipeline), reports and exports (report), the 4D
# viewer (viewer). Each is added once its folder has a CMakeLists.txt.
foreach(layer pipeline report viewer)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${layer}/CMakeLists.txt)
    add_subdirectory(${layer})
  endif()
endforeach()
add_subdirectory(tools)
add_subdirectory(tests)
if(FOOTSCAN_FUZZ)  # libFuzzer targets (the `fuzz` preset, fuzz/CMakeLists.txt)
  add_subdirectory(fuzz)
endif()
