footscan_add_library(NAME calib
  DEPS footscan::capture Ceres::ceres opencv_core opencv_imgproc opencv_calib3d opencv_aruco)
