# The footscan command. Subcommands are in cmd_*.cc, compiled as an OBJECT library so their
# static registrations always link (see command_registry.h).
file(GLOB command_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cmd_*.cc)
file(GLOB_RECURSE tool_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
list(FILTER tool_sources EXCLUDE REGEX "(_test|_benchmark|_fuzz|/main)\\.cc$")

add_library(footscan_tools_lib OBJECT ${tool_sources})
target_include_directories(footscan_tools_lib PUBLIC ${PROJECT_SOURCE_DIR} ${PROJECT_BINARY_DIR})
target_link_libraries(footscan_tools_lib PUBLIC footscan::sim CLI11::CLI11)
foreach(layer pipeline report viewer)
  if(TARGET footscan::${layer})
    target_link_libraries(footscan_tools_lib PUBLIC footscan::${layer})
  endif()
endforeach()
footscan_set_warnings(footscan_tools_lib)
add_library(footscan::tools_lib ALIAS footscan_tools_lib)

add_executable(footscan main.cc)
target_link_libraries(footscan PRIVATE footscan_tools_lib)
footscan_set_warnings(footscan)
set_target_properties(footscan PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)

file(GLOB tool_tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cc)
foreach(test_source IN LISTS tool_tests)
  footscan_add_test(FOLDER tools SOURCE ${test_source} DEPS footscan_tools_lib)
endforeach()

# The project's own foot models, built by the build (never checked in): the demo and
# integration tests use these files; unit tests build the model in-process.
set(FOOTSCAN_MODEL_DIR ${PROJECT_BINARY_DIR}/models)
add_custom_command(
  OUTPUT ${FOOTSCAN_MODEL_DIR}/footscan-foot-right.npz ${FOOTSCAN_MODEL_DIR}/footscan-foot-left.npz
  COMMAND ${CMAKE_COMMAND} -E make_directory ${FOOTSCAN_MODEL_DIR}
  COMMAND footscan model build --quiet -o ${FOOTSCAN_MODEL_DIR}/footscan-foot-right.npz
  COMMAND footscan model build --quiet --side left -o ${FOOTSCAN_MODEL_DIR}/footscan-foot-left.npz
  DEPENDS footscan
  COMMENT "Building the footscan foot models (right and left)")
add_custom_target(foot_models ALL
  DEPENDS ${FOOTSCAN_MODEL_DIR}/footscan-foot-right.npz ${FOOTSCAN_MODEL_DIR}/footscan-foot-left.npz)
