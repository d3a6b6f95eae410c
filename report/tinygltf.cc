// The one translation unit with tinygltf's implementation (see report/tinygltf.h).
#define TINYGLTF_IMPLEMENTATION
#include "report/tinygltf.h"
