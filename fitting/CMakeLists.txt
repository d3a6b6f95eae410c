footscan_add_library(NAME fitting DEPS footscan::recon Ceres::ceres PkgConfig::LIBZIP)
