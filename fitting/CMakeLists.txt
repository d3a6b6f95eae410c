footscan_add_library(NAME fitting DEPS footscan::recon Ceres::ceres PkgConfig::LIBZIP
                     TEST_DEPS footscan::sim)

# The converter test runs Debian's python3 (with python3-numpy), not a python3 found first on
# PATH (pyenv and virtualenvs usually lack numpy).
find_program(FOOTSCAN_PYTHON3 NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH)
find_program(FOOTSCAN_PYTHON3 NAMES python3)
if(TARGET fitting_supr_convert_test)
  target_compile_definitions(fitting_supr_convert_test PRIVATE
      FOOTSCAN_PYTHON3="${FOOTSCAN_PYTHON3}")
endif()
