footscan_add_library(NAME capture DEPS footscan::drivers)
# The fake GigE Vision rig binds UDP port 3956 on 127.0.0.2..; it must not overlap with the
# drivers' fake-camera tests.
set_tests_properties(capture/recorder_aravis_test PROPERTIES RESOURCE_LOCK fake_gige_loopback)
