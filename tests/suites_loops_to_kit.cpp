// The suites of the stages from the common loops to the kit, as one translation unit: each of them
// compiles most of the pipeline, so together they compile in 130-150 s where they took 229 s
// apart (GCC -O3, one core; see suites_foundation.cpp).
#include "test_loops.cpp"
#include "test_deform.cpp"
#include "test_components.cpp"
#include "test_assembly.cpp"
#include "test_pipeline.cpp"
