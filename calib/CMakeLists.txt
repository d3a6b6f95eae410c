footscan_add_library(NAME calib
  DEPS footscan::capture Ceres::ceres opencv_core opencv_imgproc opencv_calib3d opencv_aruco)
# Three 200-pose calibrations: about 30 s of CPU in release, about 200 s under ASan+UBSan, which
# ran out of the default 600 s on a loaded machine (docs/reliability-asan.md).
set_tests_properties(calib/calibrate_test PROPERTIES TIMEOUT 1200)
