# Build helpers: one library per top-level folder, one GoogleTest binary per *_test.cc,
# one Google Benchmark binary per *_benchmark.cc (built, never run by ctest).
include(GoogleTest)

set(FOOTSCAN_WARNINGS -Wall -Wextra -Wpedantic -Wshadow=local -Wnon-virtual-dtor
    -Wno-deprecated-declarations)
# GCC 12 reports false -Wrestrict/-Wstringop-overflow positives inside libstdc++'s string
# code at -O2 and above (GCC bugs 105329, 105651), and -Wmaybe-uninitialized inside
# OpenMesh and Eigen templates.
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
  list(APPEND FOOTSCAN_WARNINGS -Wno-restrict -Wno-stringop-overflow -Wno-maybe-uninitialized)
endif()

function(footscan_set_warnings target)
  target_compile_options(${target} PRIVATE $<$<COMPILE_LANGUAGE:CXX>:${FOOTSCAN_WARNINGS}>)
  if(FOOTSCAN_WERROR)
    target_compile_options(${target} PRIVATE $<$<COMPILE_LANGUAGE:CXX>:-Werror>)
  endif()
endfunction()

# footscan_add_library(NAME <folder> [DEPS <targets...>] [PRIVATE_DEPS <targets...>])
# Collects <folder>/**/*.cc except tests and benchmarks into the library footscan_<folder>,
# alias footscan::<folder>, and registers every <folder>/**/*_test.cc as the test
# <folder>/<name> with the CTest label <folder>. Include paths are rooted at the project
# (#include "core/rigid3.h").
function(footscan_add_library)
  cmake_parse_arguments(ARG "" "NAME" "DEPS;PRIVATE_DEPS;TEST_DEPS" ${ARGN})
  set(folder ${ARG_NAME})
  file(GLOB_RECURSE sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
  list(FILTER sources EXCLUDE REGEX "(_test|_benchmark|_fuzz)\\.cc$")
  list(FILTER sources EXCLUDE REGEX "/testdata/")
  set(target footscan_${folder})
  if(sources)
    add_library(${target} STATIC ${sources})
    target_include_directories(${target} PUBLIC ${PROJECT_SOURCE_DIR} ${PROJECT_BINARY_DIR})
    target_link_libraries(${target} PUBLIC ${ARG_DEPS} PRIVATE ${ARG_PRIVATE_DEPS})
    footscan_set_warnings(${target})
  else()
    add_library(${target} INTERFACE)
    target_include_directories(${target} INTERFACE ${PROJECT_SOURCE_DIR} ${PROJECT_BINARY_DIR})
    target_link_libraries(${target} INTERFACE ${ARG_DEPS})
  endif()
  add_library(footscan::${folder} ALIAS ${target})

  file(GLOB_RECURSE tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cc)
  foreach(test_source IN LISTS tests)
    footscan_add_test(FOLDER ${folder} SOURCE ${test_source} DEPS ${target} ${ARG_TEST_DEPS})
  endforeach()

  if(FOOTSCAN_BUILD_BENCHMARKS)
    file(GLOB_RECURSE benchmarks CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_benchmark.cc)
    foreach(bench_source IN LISTS benchmarks)
      get_filename_component(name ${bench_source} NAME_WE)
      add_executable(${name} ${bench_source})
      target_link_libraries(${name} PRIVATE ${target} benchmark::benchmark)
      footscan_set_warnings(${name})
      set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bench)
    endforeach()
  endif()
endfunction()

# footscan_add_test(FOLDER <folder> SOURCE <file_test.cc> [DEPS ...] [LABELS ...])
# One GoogleTest binary per source, registered as <folder>/<name> (ctest -R calib/ or
# ctest -L calib runs one module). Tests run from the build tree with FOOTSCAN_SOURCE_DIR
# and FOOTSCAN_BINARY_DIR set, so they can find tests/data and built tools.
function(footscan_add_test)
  cmake_parse_arguments(ARG "" "FOLDER;SOURCE;TIMEOUT" "DEPS;LABELS" ${ARGN})
  get_filename_component(name ${ARG_SOURCE} NAME_WE)
  set(exe ${ARG_FOLDER}_${name})
  add_executable(${exe} ${ARG_SOURCE})
  target_link_libraries(${exe} PRIVATE ${ARG_DEPS} GTest::gtest GTest::gmock GTest::gtest_main)
  target_compile_definitions(${exe} PRIVATE
      FOOTSCAN_SOURCE_DIR="${PROJECT_SOURCE_DIR}" FOOTSCAN_BINARY_DIR="${PROJECT_BINARY_DIR}")
  footscan_set_warnings(${exe})
  set_target_properties(${exe} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/tests)
  if(NOT ARG_TIMEOUT)
    set(ARG_TIMEOUT 600)
  endif()
  add_test(NAME ${ARG_FOLDER}/${name} COMMAND ${exe})
  set_tests_properties(${ARG_FOLDER}/${name} PROPERTIES
      LABELS "${ARG_FOLDER};${ARG_LABELS}" TIMEOUT ${ARG_TIMEOUT}
      ENVIRONMENT "FOOTSCAN_PROGRESS=0;FOOTSCAN_BINARY_DIR=${PROJECT_BINARY_DIR};FOOTSCAN_SOURCE_DIR=${PROJECT_SOURCE_DIR}")
  list(APPEND FOOTSCAN_ALL_TESTS ${exe})
endfunction()
