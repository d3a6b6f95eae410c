# End-to-end and integration scenarios (unit tests sit beside the code). Each *_test.cc here
# is registered as tests/<name> and may run the built `footscan` command.
file(GLOB scenario_tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cc)
foreach(test_source IN LISTS scenario_tests)
  footscan_add_test(FOLDER tests SOURCE ${test_source} DEPS footscan::tools_lib)
  get_filename_component(name ${test_source} NAME_WE)
  add_dependencies(tests_${name} footscan)
endforeach()
