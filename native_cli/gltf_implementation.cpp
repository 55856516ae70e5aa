// The one translation unit of the icomp command that compiles tinygltf's implementation.
#define ICOMP_GLTF_IMPLEMENTATION
#include "icomp/io/gltf.hpp"
