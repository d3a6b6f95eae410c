execute_process(COMMAND git describe --always --dirty WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}
                OUTPUT_VARIABLE FOOTSCAN_GIT_DESCRIBE OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
configure_file(version.h.in ${PROJECT_BINARY_DIR}/core/version.h @ONLY)

footscan_add_library(NAME core
  DEPS Eigen3::Eigen fmt::fmt spdlog::spdlog nlohmann_json::nlohmann_json TBB::tbb
       footscan_openmesh opencv_core opencv_imgproc opencv_imgcodecs Threads::Threads)
