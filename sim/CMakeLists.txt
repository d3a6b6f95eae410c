footscan_add_library(NAME sim DEPS footscan::fitting embree PkgConfig::ARAVIS opencv_imgproc)
