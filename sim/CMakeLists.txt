footscan_add_library(NAME sim DEPS footscan::fitting footscan::capture embree PkgConfig::ARAVIS opencv_imgproc)
# The served fake GigE Vision cameras bind UDP port 3956 on 127.0.0.2..; they must not overlap
# with the drivers' and capture's fake-camera tests.
set_tests_properties(sim/sim_serve_test PROPERTIES RESOURCE_LOCK fake_gige_loopback)
