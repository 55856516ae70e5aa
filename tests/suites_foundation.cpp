// The suites of the mesh core, readers and writers, spatial trees and the solver, as one
// translation unit. The core is header-only, so every translation unit compiles each core function
// it uses; the suites of one stage range share a unit (tests/CMakeLists.txt).
#include "test_core.cpp"
#include "test_io.cpp"
#include "test_spatial.cpp"
#include "test_optim.cpp"
