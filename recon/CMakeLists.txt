footscan_add_library(NAME recon DEPS footscan::calib embree opencv_calib3d opencv_imgproc
                     TEST_DEPS footscan::sim)
# The depth benchmark renders its frameset with the simulator (a layer above recon); only the
# benchmark binary links it, never the library.
if(TARGET recon_depth_benchmark)
  target_link_libraries(recon_depth_benchmark PRIVATE footscan::sim)
endif()
