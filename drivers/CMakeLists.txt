footscan_add_library(NAME drivers
  TEST_DEPS PkgConfig::UMOCKDEV
  DEPS footscan::core PkgConfig::ARAVIS PkgConfig::LIBUSB)
