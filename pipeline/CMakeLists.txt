footscan_add_library(NAME pipeline DEPS footscan::sim)

# The batch tests run the built `footscan` command (a child process they kill and restart,
# and the Slurm array tasks); the Slurm test needs a running Slurm (tools/setup-test-env.sh).
foreach(test batch_local_test batch_slurm_test)
  if(TARGET pipeline_${test})
    add_dependencies(pipeline_${test} footscan)
  endif()
endforeach()
if(TEST pipeline/batch_slurm_test)
  set_tests_properties(pipeline/batch_slurm_test PROPERTIES LABELS "pipeline;slurm"
                       RESOURCE_LOCK slurm)
endif()
