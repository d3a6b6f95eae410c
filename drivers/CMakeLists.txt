footscan_add_library(NAME drivers
  TEST_DEPS PkgConfig::UMOCKDEV
  DEPS footscan::core PkgConfig::ARAVIS PkgConfig::LIBUSB)
# The fake GigE Vision cameras bind UDP port 3956 on 127.0.0.2..; tests that run them must not
# overlap (other modules' fake-camera tests should take the same lock).
set_tests_properties(drivers/aravis_test PROPERTIES RESOURCE_LOCK fake_gige_loopback)
