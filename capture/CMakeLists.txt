footscan_add_library(NAME capture DEPS footscan::drivers TEST_DEPS PkgConfig::UMOCKDEV)
# The fake GigE Vision rig binds UDP port 3956 on 127.0.0.2..; it must not overlap with the
# drivers' fake-camera tests. recorder_faults_test runs fake cameras too (127.0.0.8, .9).
set_tests_properties(capture/recorder_aravis_test capture/recorder_faults_test
                     PROPERTIES RESOURCE_LOCK fake_gige_loopback)
