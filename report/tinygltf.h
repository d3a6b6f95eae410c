// tinygltf (Debian libtinygltf-dev) as footscan uses it: glTF 2.0 models in memory, read and
// written without images (no stb), JSON through the system nlohmann-json. Include this, never
// <tiny_gltf.h> directly, so every translation unit sees the same configuration; the
// implementation is compiled once, in report/tinygltf.cc.
#pragma once

#ifndef TINYGLTF_NO_STB_IMAGE
#define TINYGLTF_NO_STB_IMAGE
#endif
#ifndef TINYGLTF_NO_STB_IMAGE_WRITE
#define TINYGLTF_NO_STB_IMAGE_WRITE
#endif
#ifndef TINYGLTF_NO_EXTERNAL_IMAGE
#define TINYGLTF_NO_EXTERNAL_IMAGE
#endif

#include <tiny_gltf.h>
