# Session reports (static HTML) and exports (PLY/OBJ, glTF 2.0, CSV). tinygltf is header-only
# (Debian libtinygltf-dev: /usr/include/tiny_gltf.h, built against the system nlohmann-json);
# report/tinygltf.cc holds its implementation, without stb (no images are read or written).
find_path(TINYGLTF_INCLUDE_DIR tiny_gltf.h REQUIRED)
add_library(footscan_tinygltf INTERFACE)
target_include_directories(footscan_tinygltf SYSTEM INTERFACE ${TINYGLTF_INCLUDE_DIR})
target_link_libraries(footscan_tinygltf INTERFACE nlohmann_json::nlohmann_json)
footscan_add_library(NAME report DEPS footscan::sim footscan_tinygltf opencv_imgcodecs opencv_imgproc)
