footscan_add_library(NAME capture DEPS footscan::drivers)
