# libFuzzer targets, one per parser of outside data (docs/reliability.md). Built only with
# -DFOOTSCAN_FUZZ=ON and clang (the `asan` and `fuzz` presets): the libraries are then compiled with
# -fsanitize=fuzzer-no-link,address,undefined and each target links libFuzzer's main.
#   cmake --preset fuzz && cmake --build build/asan --target fuzzers   (or: make fuzz)
#   build/asan/fuzz/rig_fuzz fuzz/corpus/rig_fuzz -max_total_time=60
# tools/ci/run-fuzzers.sh runs every target for a bounded time on its corpus (fuzz/corpus/).
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "FOOTSCAN_FUZZ needs clang (libFuzzer): configure with the `fuzz` preset "
                      "or -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_C_COMPILER=clang")
endif()
if(NOT CMAKE_CXX_FLAGS MATCHES "fuzzer-no-link")
  message(WARNING "FOOTSCAN_FUZZ without -fsanitize=fuzzer-no-link in CMAKE_CXX_FLAGS: the "
                  "libraries carry no coverage instrumentation (use the `fuzz` preset)")
endif()

# The model-file readers are compiled into their targets from their sources (they depend only
# on core and libzip), so the fuzz build does not compile recon/ and fitting/ as a whole.
# The deformer network's weights and dataset readers likewise (deformer_network*.cc and
# deformer_dataset.cc need only the npz reader, core and Eigen).
file(GLOB footscan_fuzz_npz_sources CONFIGURE_DEPENDS
     ${PROJECT_SOURCE_DIR}/fitting/npz*.cc ${PROJECT_SOURCE_DIR}/fitting/supr_io*.cc
     ${PROJECT_SOURCE_DIR}/fitting/deformer_network*.cc
     ${PROJECT_SOURCE_DIR}/fitting/deformer_dataset.cc)
list(FILTER footscan_fuzz_npz_sources EXCLUDE REGEX "(_test|_benchmark|_fuzz)\\.cc$")
add_library(footscan_fuzz_model_io STATIC ${footscan_fuzz_npz_sources})
target_link_libraries(footscan_fuzz_model_io PUBLIC footscan::core PkgConfig::LIBZIP)
# The board file and detection cache readers (calib/board.cc, calib/detection_cache.cc) need
# only core and OpenCV: compiled here so the fuzz build does not build calib/ as a whole.
add_library(footscan_fuzz_calib_io STATIC ${PROJECT_SOURCE_DIR}/calib/board.cc
                                          ${PROJECT_SOURCE_DIR}/calib/detection_cache.cc)
target_link_libraries(footscan_fuzz_calib_io PUBLIC footscan::core opencv_core opencv_imgproc
                                                    opencv_aruco)

set(FOOTSCAN_FUZZERS)
# footscan_add_fuzzer(<name> DEPS <libs...>): fuzz/<name>.cc -> build/.../fuzz/<name>.
function(footscan_add_fuzzer name)
  cmake_parse_arguments(ARG "" "" "DEPS" ${ARGN})
  add_executable(${name} ${name}.cc)
  target_link_libraries(${name} PRIVATE ${ARG_DEPS})
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR})
  target_compile_options(${name} PRIVATE -fsanitize=fuzzer)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  footscan_set_warnings(${name})
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/fuzz)
  set(FOOTSCAN_FUZZERS ${FOOTSCAN_FUZZERS} ${name} PARENT_SCOPE)
endfunction()

footscan_add_fuzzer(frame_record_fuzz DEPS footscan::capture)
footscan_add_fuzzer(segment_fuzz DEPS footscan::capture)
footscan_add_fuzzer(session_index_fuzz DEPS footscan::capture)
footscan_add_fuzzer(session_json_fuzz DEPS footscan::capture)
footscan_add_fuzzer(capture_config_fuzz DEPS footscan::capture)
footscan_add_fuzzer(rig_fuzz DEPS footscan::calib)
footscan_add_fuzzer(board_fuzz DEPS footscan_fuzz_calib_io)
footscan_add_fuzzer(npy_fuzz DEPS footscan_fuzz_model_io)
footscan_add_fuzzer(npz_fuzz DEPS footscan_fuzz_model_io)
footscan_add_fuzzer(supr_model_fuzz DEPS footscan_fuzz_model_io)
footscan_add_fuzzer(mesh_ply_fuzz DEPS footscan::core)
footscan_add_fuzzer(mesh_obj_fuzz DEPS footscan::core)
footscan_add_fuzzer(mesh_stl_fuzz DEPS footscan::core)
footscan_add_fuzzer(trigger_protocol_fuzz DEPS footscan::drivers)
footscan_add_fuzzer(json_fuzz DEPS footscan::core)
footscan_add_fuzzer(deformer_network_fuzz DEPS footscan_fuzz_model_io)
footscan_add_fuzzer(deformer_dataset_fuzz DEPS footscan_fuzz_model_io)
footscan_add_fuzzer(detection_cache_fuzz DEPS footscan_fuzz_calib_io)
# These two readers sit in libraries that need most of the project (ParseBatchPlan takes the
# frame-range parser of recon/, ParseSimScene the option checks of the renderer): the fuzz
# build compiles pipeline/ and sim/ for them.
footscan_add_fuzzer(batch_plan_fuzz DEPS footscan::pipeline)
footscan_add_fuzzer(sim_scene_fuzz DEPS footscan::sim)

# Writes the seed corpora from the project's own writers (fuzz/corpus/ keeps the result):
#   build/asan/fuzz/make_fuzz_seeds fuzz/corpus
add_executable(make_fuzz_seeds make_fuzz_seeds.cc)
target_link_libraries(make_fuzz_seeds PRIVATE footscan::calib footscan_fuzz_model_io)
footscan_set_warnings(make_fuzz_seeds)
set_target_properties(make_fuzz_seeds PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/fuzz)

add_custom_target(fuzzers DEPENDS ${FOOTSCAN_FUZZERS})
target_compile_definitions(make_fuzz_seeds PRIVATE FOOTSCAN_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
