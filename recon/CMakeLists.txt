footscan_add_library(NAME recon DEPS footscan::calib embree opencv_calib3d)
