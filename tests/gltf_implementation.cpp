// tinygltf's implementation, compiled once per build for every test executable (the io,
// collection and components suites read or write glTF) instead of in each suite that does.
#define ICOMP_GLTF_IMPLEMENTATION
#include "icomp/io/gltf.hpp"
