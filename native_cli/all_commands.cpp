// Every command as one translation unit: the core is header-only, and build and eval each compiled
// the whole pipeline on their own (GCC -O3: 330 s for the five files apart, 140-147 s together).
#include "command_inspect.cpp"
#include "command_example.cpp"
#include "command_build.cpp"
#include "command_assemble.cpp"
#include "command_eval.cpp"
#include "command_subset.cpp"
#include "command_plate.cpp"
