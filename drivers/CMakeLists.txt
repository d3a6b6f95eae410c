footscan_add_library(NAME drivers
  DEPS footscan::core PkgConfig::ARAVIS PkgConfig::LIBUSB)
